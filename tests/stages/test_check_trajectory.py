"""check-trajectory: exit 0 for what a Panda runs, 1 with the joint and the ratio for what it
would stop, 2 for a file that is no trajectory."""

import numpy as np

from cfplan.robot.timing import JointLimits, ee_path, retime
from cfplan.storage.run_outputs import write_trajectory_csv
from tests.robot.test_timing import planner_like_path
from tests.test_bad_inputs import invoke


def test_a_retimed_path_passes_and_the_planners_own_timing_does_not(tmp_path):
    t, q = planner_like_path()
    good = retime(q, t, JointLimits.datasheet(0.8), 1000.0)
    write_trajectory_csv(tmp_path / "good.csv", good, ee_path(good.q))
    code, out, _ = invoke("check-trajectory", str(tmp_path / "good.csv"))
    assert code == 0 and out.startswith("within the datasheet limits")
    # the planner's own samples at 50 Hz, starting at speed from rest
    raw = type(good)(t, q, np.zeros_like(q), np.zeros_like(q), 50.0, good.ratios, 0.0)
    write_trajectory_csv(tmp_path / "raw.csv", raw, ee_path(q))
    code, out, _ = invoke("check-trajectory", str(tmp_path / "raw.csv"))
    assert code == 1 and out.startswith("not executable: joint ") and " x " in out


def test_a_file_that_is_no_trajectory_is_a_user_error(tmp_path):
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    code, _, err = invoke("check-trajectory", str(tmp_path / "x.csv"))
    assert code == 2 and err.startswith("error:") and len(err.strip().splitlines()) == 1
