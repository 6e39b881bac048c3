"""trajectory.csv as a robot program reads it, and the output folder of a planning run."""

import numpy as np
import pytest

from cfplan.errors import CfplanError
from cfplan.robot.panda import PLAN_Q_LOWER, PLAN_Q_UPPER
from cfplan.robot.timing import JointLimits, ee_path, retime
from cfplan.storage.run_outputs import (
    TRAJECTORY_COLUMNS,
    output_folder,
    read_trajectory_csv,
    write_trajectory_csv,
)


def a_trajectory():
    q = np.linspace(PLAN_Q_LOWER * 0.2, PLAN_Q_UPPER * 0.2, 6)
    return retime(q, np.arange(6.0), JointLimits.datasheet(0.8), 250.0)


def test_trajectory_csv_round_trips_times_and_joints(tmp_path):
    tr = a_trajectory()
    path = tmp_path / "trajectory.csv"
    write_trajectory_csv(path, tr, ee_path(tr.q))
    assert path.read_text().splitlines()[0].split(",") == list(TRAJECTORY_COLUMNS)
    t, q = read_trajectory_csv(path)
    np.testing.assert_allclose(t, tr.t, atol=1e-9)
    np.testing.assert_allclose(q, tr.q, atol=1e-9)


def test_a_file_of_other_columns_is_refused(tmp_path):
    path = tmp_path / "other.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(CfplanError, match="not a trajectory.csv"):
        read_trajectory_csv(path)


def test_a_folder_made_and_left_empty_by_a_failed_command_is_removed(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(RuntimeError), output_folder(out):
        raise RuntimeError("the command failed before writing anything")
    assert not out.exists()
    (tmp_path / "kept").mkdir()
    with pytest.raises(RuntimeError), output_folder(tmp_path / "kept"):
        raise RuntimeError("a folder the user made stays")
    assert (tmp_path / "kept").is_dir()
