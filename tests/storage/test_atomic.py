"""Whole files or none, one writer per output, and no temporaries a killed run left."""

import os

import pytest

from cfplan.errors import CfplanError
from cfplan.storage.atomic import atomic_write_text, output_lock


def test_a_second_writer_of_one_output_is_refused_while_the_first_holds_it(tmp_path):
    out = tmp_path / "labels.h5"
    refused = pytest.raises(CfplanError, match="another cfplan run is writing")
    with output_lock(out), refused, output_lock(out):
        pass
    with output_lock(out):  # released: the next run takes it
        pass
    assert list(tmp_path.iterdir()) == []  # the lock file goes with the run


def test_a_lock_file_a_killed_run_left_is_taken_over(tmp_path):
    out = tmp_path / "m.pt"
    (tmp_path / ".m.pt.lock").write_text("")  # held by no process
    with output_lock(out):
        pass
    assert list(tmp_path.iterdir()) == []


def test_a_finished_write_removes_the_temporaries_of_killed_runs(tmp_path):
    out = tmp_path / "summary.json"
    dead = tmp_path / ".summary.json.999999999.tmp"  # beyond any pid_max: no such process
    alive = tmp_path / f".summary.json.{os.getppid()}.tmp"  # a live process's: kept
    other = tmp_path / ".other.json.999999999.tmp"
    for p in (dead, alive, other):
        p.write_text("half")
    atomic_write_text(out, "{}")
    assert out.read_text() == "{}"
    assert not dead.exists() and alive.exists() and other.exists()
