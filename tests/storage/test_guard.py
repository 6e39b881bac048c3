"""What an --out may be: never an input, never an existing file of another kind."""

import h5py
import numpy as np
import pytest
import torch
import yaml
from PIL import Image, PngImagePlugin

from cfplan.errors import CfplanError
from cfplan.storage.atomic import atomic_write, atomic_write_text
from cfplan.storage.guard import FOLDER, GAINS_YAML, MODEL, PNG, check_output, file_kind


def test_file_kinds(tmp_path):
    h5 = tmp_path / "s.h5"
    with h5py.File(h5, "w") as f:
        f.attrs["kind"] = "cfplan.scenes"
    torch.save({"kind": "cfplan.model"}, tmp_path / "m.pt")
    (tmp_path / "g.yaml").write_text(yaml.safe_dump({"k_p": [1] * 7, "r_d": 0.3}))
    (tmp_path / "c.yaml").write_text(yaml.safe_dump({"base_T_camera": np.eye(4).tolist()}))
    Image.fromarray(np.zeros((4, 4), np.uint16)).save(tmp_path / "d.png")
    Image.fromarray(np.zeros((4, 4, 3), np.uint8)).save(tmp_path / "p.png")
    tag = PngImagePlugin.PngInfo()
    tag.add_text("Software", "cfplan")
    Image.fromarray(np.zeros((4, 4, 3), np.uint8)).save(tmp_path / "c.png", pnginfo=tag)
    (tmp_path / "notes.txt").write_text("hello")
    assert file_kind(h5) == "cfplan.scenes"
    assert file_kind(tmp_path / "m.pt") == MODEL
    assert file_kind(tmp_path / "g.yaml") == GAINS_YAML
    assert file_kind(tmp_path / "c.yaml") == "a camera file"
    assert file_kind(tmp_path / "d.png") == "a 16-bit depth image"
    assert file_kind(tmp_path / "p.png") == "a PNG picture that cfplan did not draw"
    assert file_kind(tmp_path / "c.png") == PNG
    assert file_kind(tmp_path) == FOLDER
    assert file_kind(tmp_path / "notes.txt") == "a file of another kind"


def test_check_output_refuses_inputs_and_other_kinds(tmp_path):
    inp = tmp_path / "in.yaml"
    inp.write_text("a: 1")
    with pytest.raises(CfplanError, match="also the --camera input"):
        check_output(tmp_path / "." / "in.yaml", GAINS_YAML, {"--camera": inp})
    with pytest.raises(CfplanError, match="not a 'cfplan.gains' file"):
        check_output(inp, GAINS_YAML, {})
    with pytest.raises(CfplanError, match="does not exist"):
        check_output(tmp_path / "missing" / "g.yaml", GAINS_YAML, {})
    assert check_output(tmp_path / "new.yaml", GAINS_YAML, {}) == tmp_path / "new.yaml"
    assert check_output(tmp_path, FOLDER, {}) == tmp_path


def test_atomic_write_keeps_the_old_file_when_the_writer_fails(tmp_path):
    target = tmp_path / "out.txt"
    atomic_write_text(target, "old")

    def fails(tmp):
        tmp.write_text("half")
        raise RuntimeError("killed")

    with pytest.raises(RuntimeError):
        atomic_write(target, fails)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_the_hdf5_signature_is_found_where_h5py_finds_it(tmp_path):
    """At offset 0, after a user block (512, 1024, ...), and not in a file of another kind."""
    import h5py

    from cfplan.storage.guard import _has_hdf5_signature

    plain = tmp_path / "plain.h5"
    with h5py.File(plain, "w") as f:
        f.attrs["kind"] = "x"
    blocked = tmp_path / "blocked.h5"
    with h5py.File(blocked, "w", userblock_size=1024) as f:
        f.attrs["kind"] = "x"
    text = tmp_path / "text.yaml"
    text.write_text("gains: [1]\n" * 200)
    tiny = tmp_path / "tiny"
    tiny.write_bytes(b"\x89HD")
    for path in (plain, blocked, text, tiny):
        assert _has_hdf5_signature(path) == h5py.is_hdf5(path), path
    assert _has_hdf5_signature(blocked)
