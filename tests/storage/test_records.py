import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest

from cfplan.errors import StoreError
from cfplan.storage.records import RecordReader, RecordWriter, partial_path

KIND, SCHEMA = "cfplan.test", 3


def test_round_trip(tmp_path):
    path = tmp_path / "r.h5"
    with RecordWriter(path, KIND, SCHEMA, {"config": "a: 1"}) as w:
        w.write(0, {"x": np.arange(5.0)}, {"seed": 7})
        w.write(2, {"x": np.ones((100, 100))}, {"seed": 8})
    with RecordReader(path, KIND, SCHEMA) as r:
        assert r.indices == [0, 2]
        np.testing.assert_array_equal(r.group(0)["x"][()], np.arange(5.0))
        assert r.group(2).attrs["seed"] == 8
        assert r.attrs["config"] == "a: 1"
        assert "code_version" in r.attrs
        with pytest.raises(StoreError, match="no scene 1"):
            r.group(1)


def test_newer_schema_and_other_kind_are_refused(tmp_path):
    path = tmp_path / "r.h5"
    with RecordWriter(path, KIND, SCHEMA + 1, {}) as w:
        w.write(0, {"x": np.zeros(1)}, {})
    with pytest.raises(StoreError, match=r"schema version 4 \(newer\)"):
        RecordReader(path, KIND, SCHEMA)
    with pytest.raises(StoreError, match="expected a 'cfplan.other' file"):
        RecordReader(path, "cfplan.other", SCHEMA + 1)


def test_a_whole_file_of_an_older_schema_is_regenerated_a_newer_one_kept(tmp_path):
    path = tmp_path / "r.h5"
    with RecordWriter(path, KIND, SCHEMA - 1, {}, resumable=False) as w:
        w.write(0, {"x": np.zeros(1)}, {})
    with RecordWriter(path, KIND, SCHEMA, {}, resumable=False) as w:  # regenerating it
        w.write(0, {"x": np.ones(1)}, {})
    with RecordReader(path, KIND, SCHEMA) as r:
        assert r.group(0)["x"][0] == 1.0
    with pytest.raises(StoreError, match="newer"):
        RecordWriter(path, KIND, SCHEMA - 1, {}, resumable=False)
    with pytest.raises(StoreError, match="older"):  # resumable files are never replaced
        RecordWriter(path, KIND, SCHEMA + 1, {"a": 1})
    with RecordReader(path, KIND, SCHEMA) as r:
        assert r.group(0)["x"][0] == 1.0


def test_foreign_files_are_refused(tmp_path):
    plain = tmp_path / "plain.h5"
    with h5py.File(plain, "w") as f:
        f["x"] = 1
    with pytest.raises(StoreError, match="not a cfplan file"):
        RecordReader(plain, KIND, SCHEMA)
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(StoreError, match="cannot read"):
        RecordReader(text, KIND, SCHEMA)
    with pytest.raises(StoreError, match="not found"):
        RecordReader(tmp_path / "missing.h5", KIND, SCHEMA)


def test_resume_refuses_other_header(tmp_path):
    path = tmp_path / "r.h5"
    RecordWriter(path, KIND, SCHEMA, {"root_seed": 1}).close()
    with pytest.raises(StoreError, match="different 'root_seed'"):
        RecordWriter(path, KIND, SCHEMA, {"root_seed": 2})


def test_uncommitted_records_are_invisible_and_replaced(tmp_path):
    path = tmp_path / "r.h5"
    with RecordWriter(path, KIND, SCHEMA, {}) as w:
        w.write(0, {"x": np.zeros(3)}, {})
    with h5py.File(path, "a") as f:  # a record whose writer died before committing
        f.create_group("scene_000001")["x"] = np.ones(3)
    with RecordReader(path, KIND, SCHEMA) as r:
        assert r.indices == [0]
    with RecordWriter(path, KIND, SCHEMA, {}) as w:
        assert w.committed() == {0}
        w.write(1, {"x": np.full(3, 2.0)}, {})
    with RecordReader(path, KIND, SCHEMA) as r:
        np.testing.assert_array_equal(r.group(1)["x"][()], np.full(3, 2.0))


WRITER = textwrap.dedent(
    """
    import sys
    import numpy as np
    from cfplan.storage.records import RecordWriter
    w = RecordWriter(sys.argv[1], "cfplan.test", 3, {"config": "x"})
    start = len(w.committed())
    for k in range(start, 100000):
        w.write(k, {"big": np.full((200, 300), float(k)), "small": np.arange(k + 1)}, {"k": k})
        print(k, flush=True)
    """
)


@pytest.mark.parametrize("delay", [0.0, 0.013, 0.031])
def test_writer_killed_mid_run_keeps_every_committed_record(tmp_path, delay):
    path = tmp_path / "crash.h5"
    committed: list[int] = []
    for _round in range(2):  # kill, resume, kill again
        proc = subprocess.Popen(
            [sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, text=True
        )
        for _ in range(4):
            committed.append(int(proc.stdout.readline()))
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        committed.extend(int(line) for line in proc.stdout.read().split())
    assert not path.exists()  # unfinished: it grows beside the target
    with RecordReader(partial_path(path), KIND, SCHEMA) as r:
        assert set(committed) <= set(r.indices)
        for k in r.indices:
            g = r.group(k)
            assert g["big"][()].mean() == k
            assert g["small"].shape == (k + 1,)
    assert r.indices == list(range(len(r.indices)))


def test_a_failed_run_leaves_no_stub_and_a_finished_one_is_renamed(tmp_path):
    path = tmp_path / "r.h5"
    with pytest.raises(RuntimeError), RecordWriter(path, KIND, SCHEMA, {"config": "bad"}):
        raise RuntimeError("the first scene failed")
    assert not path.exists() and not partial_path(path).exists()
    with RecordWriter(path, KIND, SCHEMA, {"config": "fixed"}) as w:  # the corrected rerun
        w.write(0, {"x": np.zeros(1)}, {})
        assert partial_path(path).exists() and not path.exists()
    assert path.exists() and not partial_path(path).exists()


def test_a_failed_run_keeps_its_records_for_the_resume(tmp_path):
    path = tmp_path / "r.h5"
    with pytest.raises(RuntimeError), RecordWriter(path, KIND, SCHEMA, {}) as w:
        w.write(0, {"x": np.zeros(1)}, {})
        raise RuntimeError("scene 1 failed")
    with RecordWriter(path, KIND, SCHEMA, {}) as w:
        assert w.committed() == {0}
    with RecordReader(path, KIND, SCHEMA) as r:
        assert r.indices == [0]


def test_a_whole_file_replaces_the_old_one_only_on_success(tmp_path):
    path = tmp_path / "results.h5"
    with RecordWriter(path, KIND, SCHEMA, {"run": 1}, resumable=False) as w:
        w.write(0, {"x": np.zeros(1)}, {})
    before = path.read_bytes()
    with pytest.raises(RuntimeError), RecordWriter(path, KIND, SCHEMA, {"run": 2}, resumable=False):
        raise RuntimeError("evaluation failed")
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.h5"]


def test_a_finished_file_is_extended_by_a_whole_new_file_never_in_place(tmp_path):
    path = tmp_path / "grow.h5"
    with RecordWriter(path, KIND, SCHEMA, {"config": "x"}) as w:
        for k in range(2):
            w.write(k, {"x": np.full(3, float(k))}, {})
    before = path.read_bytes()
    with pytest.raises(RuntimeError), RecordWriter(path, KIND, SCHEMA, {"config": "x"}) as w:
        assert w.committed() == {0, 1}
        w.write(2, {"x": np.full(3, 2.0)}, {})
        raise RuntimeError("killed after scene 2")
    assert path.read_bytes() == before  # the finished file was not touched
    with RecordReader(partial_path(path), KIND, SCHEMA) as r:
        assert r.indices == [2]
    with RecordWriter(path, KIND, SCHEMA, {"config": "x"}) as w:
        assert w.committed() == {0, 1, 2}
        w.write(3, {"x": np.full(3, 3.0)}, {})
    assert not partial_path(path).exists()
    with RecordReader(path, KIND, SCHEMA) as r:
        assert r.indices == [0, 1, 2, 3]
        assert [r.group(k)["x"][0] for k in r.indices] == [0.0, 1.0, 2.0, 3.0]


def test_a_scene_seen_with_another_voxel_radius_keeps_its_centres(tmp_path):
    from pathlib import Path

    from cfplan.config import load_config
    from cfplan.stages.gen_scenes import run as generate_scenes
    from cfplan.storage.scenes import ScenesFile

    cfg = load_config(Path(__file__).resolve().parents[2] / "configs" / "smoke.yaml")
    generate_scenes(cfg, 1, 0, tmp_path / "s.h5")
    with ScenesFile(tmp_path / "s.h5") as sf:
        rec = sf.read(0)
    small = rec.with_voxel_radius(0.01)
    np.testing.assert_array_equal(small.voxels[:, :3], rec.voxels[:, :3])
    assert np.all(small.voxels[:, 3] == 0.01)
    assert np.all(rec.voxels[:, 3] == cfg.perception.voxel_radius)  # the record is untouched
