"""Write an evaluate folder's report.md again from its results.h5 with this code's report
(tables added since the run), keeping the command that made the results.

    python scripts/rereport.py runs/choice/eval
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from cfplan.evaluation.report import report_markdown
from cfplan.storage.atomic import atomic_write_text
from cfplan.storage.results import read_families, read_results


def main() -> None:
    folder = Path(sys.argv[1])
    report = folder / "report.md"
    made = re.search(r"Made by: `(.*)`", report.read_text())
    command = made.group(1) if made else ""
    results = folder / "results.h5"
    text = report_markdown(read_results(results), read_families(results), command)
    atomic_write_text(report, text)
    print(f"wrote {report}")


if __name__ == "__main__":
    sys.exit(main())
