"""Labelling real scenes through the real rollout: workers, Dask, resume, bad input."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cfplan.config import load_config
from cfplan.errors import CfplanError, StoreError
from cfplan.label.run import LabelRequest, label_scenes
from cfplan.storage.labels import LabelsFile
from cfplan.storage.records import partial_path
from tests.conftest import ROOT, SMOKE, no_process_left, run_cli

pytestmark = pytest.mark.slow  # subprocesses, HEBO or Dask: make test-all

ARGS = ["--evals", "16", "--batch", "8", "--config", str(SMOKE)]


def smoke_label_cfg():
    return load_config(SMOKE, ["label.evals=16", "label.batch=8"])


def read_labels(path):
    with LabelsFile(path) as f:
        return {k: f.read(k) for k in f.indices}


def assert_same_labels(a, b):
    assert sorted(a) == sorted(b)
    for k in a:
        np.testing.assert_allclose(a[k].gains, b[k].gains, rtol=1e-12)
        np.testing.assert_allclose(a[k].history_cost, b[k].history_cost, rtol=1e-12)
        assert a[k].cost == pytest.approx(b[k].cost, rel=1e-12)


@pytest.fixture(scope="module")
def serial_labels(tmp_path_factory, smoke_scenes):
    out = tmp_path_factory.mktemp("labels") / "serial.h5"
    summary = label_scenes(LabelRequest(scenes=smoke_scenes, out=out), smoke_label_cfg())
    assert summary.labelled == 4
    return out


def test_real_labelling_keeps_the_surrogate_and_never_loses_to_the_default(serial_labels):
    labels = read_labels(serial_labels)
    for rec in labels.values():
        assert rec.gp_fallbacks == 0, "HEBO's GP fell back to random predictions"
        assert rec.history_gains.shape == (16, 36) and rec.history_cost.shape == (16,)
        assert rec.cost <= rec.default_cost or (rec.success and not rec.default_success)
        assert rec.success >= rec.default_success


def test_two_workers_and_dask_give_the_same_labels(tmp_path, smoke_scenes, serial_labels):
    cfg = smoke_label_cfg()
    pooled = tmp_path / "pool.h5"
    label_scenes(LabelRequest(scenes=smoke_scenes, out=pooled, workers=2), cfg)
    assert_same_labels(read_labels(serial_labels), read_labels(pooled))
    dask = tmp_path / "dask.h5"
    label_scenes(LabelRequest(scenes=smoke_scenes, out=dask, workers=2, backend="dask"), cfg)
    assert_same_labels(read_labels(serial_labels), read_labels(dask))


def test_killed_run_resumes_to_the_uninterrupted_result(tmp_path, smoke_scenes, serial_labels):
    out = tmp_path / "killed.h5"
    cmd = [
        sys.executable,
        "-c",
        "from cfplan.cli import main; main()",
        "label",
        "--scenes",
        str(smoke_scenes),
        "--out",
        str(out),
        "--workers",
        "1",
        *ARGS,
    ]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    seen = b""
    deadline = time.time() + 300
    while b"1/4" not in seen and time.time() < deadline:  # progress bar: one scene written
        chunk = os.read(proc.stderr.fileno(), 4096)
        if not chunk:
            break
        seen += chunk
    os.kill(proc.pid, signal.SIGKILL)  # kill -9 the writer alone, mid-run
    proc.wait()
    assert no_process_left(session=proc.pid, within=5.0), "a worker outlived its parent"
    partial = read_labels(partial_path(out))
    assert 1 <= len(partial) < 4
    done = run_cli("label", "--scenes", str(smoke_scenes), "--out", str(out), *ARGS)
    assert done.returncode == 0, done.stderr
    assert f"({len(partial)} already in" in done.stdout
    assert_same_labels(read_labels(serial_labels), read_labels(out))


def test_bad_input(tmp_path, smoke_scenes, smoke_cfg, serial_labels):
    def err(*args):
        proc = run_cli("label", *args)
        assert proc.returncode == 2, proc.stderr
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error:"), proc.stderr
        return lines[0]

    out = str(tmp_path / "l.h5")
    assert "not found" in err("--scenes", str(tmp_path / "none.h5"), "--out", out, *ARGS)
    assert "must be at least batch" in err(
        "--scenes",
        str(smoke_scenes),
        "--out",
        out,
        "--evals",
        "4",
        "--batch",
        "8",
        "--config",
        str(SMOKE),
    )
    assert "cannot reach the Dask scheduler" in err(
        "--scenes",
        str(smoke_scenes),
        "--out",
        out,
        "--backend",
        "dask",
        "--scheduler",
        "tcp://127.0.0.1:9",
        *ARGS,
    )
    # Labels of other scenes: a resume into them is refused, and the file is untouched.
    from cfplan.stages.gen_scenes import run as generate_scenes

    other = tmp_path / "other.h5"
    generate_scenes(smoke_cfg, 1, 999, other)
    before = serial_labels.read_bytes()
    assert "different 'scenes_fingerprint'" in err(
        "--scenes", str(other), "--out", str(serial_labels), *ARGS
    )
    assert serial_labels.read_bytes() == before
    assert "expected a 'cfplan.scenes' file" in err(
        "--scenes", str(serial_labels), "--out", out, *ARGS
    )


def test_config_errors_are_user_errors(smoke_scenes, tmp_path):
    with pytest.raises(CfplanError, match="label.space"):
        load_config(SMOKE, ["label.space=wide"])
    with pytest.raises(StoreError):
        label_scenes(
            LabelRequest(scenes=tmp_path / "missing.h5", out=tmp_path / "x.h5"), smoke_label_cfg()
        )


def test_labelling_the_first_scenes_then_the_rest_equals_one_run(
    tmp_path, smoke_scenes, serial_labels
):
    out = tmp_path / "steps.h5"
    first = label_scenes(LabelRequest(scenes=smoke_scenes, out=out, first=2), smoke_label_cfg())
    assert (first.labelled, sorted(read_labels(out))) == (2, [0, 1])
    rest = label_scenes(LabelRequest(scenes=smoke_scenes, out=out), smoke_label_cfg())
    assert (rest.labelled, rest.already) == (2, 2)
    assert_same_labels(read_labels(out), read_labels(serial_labels))
