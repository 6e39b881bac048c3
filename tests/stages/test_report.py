"""cfplan report: report.md again from results.h5, keeping the command that made it."""

import pytest

from cfplan.errors import CfplanError
from cfplan.stages import report
from cfplan.storage.results import METRICS, ResultsWriter


def an_evaluation(folder, methods=("default", "rrt-connect")):
    folder.mkdir()
    with ResultsWriter(folder / "results.h5", list(methods), {"config": "{}"}) as writer:
        for k in range(3):
            runs = {m: {metric: float(k % 2) for metric in METRICS} for m in methods}
            writer.write(
                k,
                runs,
                {"index": k, "family": "shelf", "straight_blocked": False, "goal_clearance": 0.1},
            )
    return folder


def test_the_report_is_rebuilt_with_the_command_kept(tmp_path):
    folder = an_evaluation(tmp_path / "eval")
    (folder / "report.md").write_text(
        "# old\n Made by: `cfplan evaluate --scenes T.h5 --out eval`\n"
    )
    written = report.run(folder)
    text = written.read_text()
    assert "Made by: `cfplan evaluate --scenes T.h5 --out eval`" in text
    assert "default" in text and "rrt-connect" in text and "# old" not in text
    assert sorted(p.name for p in folder.iterdir()) == ["report.md", "results.h5"]


def test_a_folder_without_results_is_refused(tmp_path):
    with pytest.raises(CfplanError, match="results.h5"):
        report.run(tmp_path)
    with pytest.raises(CfplanError, match="not a folder"):
        report.run(tmp_path / "missing")
