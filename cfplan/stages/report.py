"""`cfplan report DIR`: write an evaluate folder's report.md again from its results.h5 with
this version's tables, keeping the command that made the results (read from the old
report's "Made by" line; none where the report is gone)."""

from __future__ import annotations

import re
from pathlib import Path

from cfplan.errors import CfplanError
from cfplan.evaluation.report import report_markdown
from cfplan.storage.atomic import atomic_write_text
from cfplan.storage.results import read_families, read_motions, read_results

MADE_BY = re.compile(r"Made by: `(.*)`")


def run(folder: str | Path) -> Path:
    """Rewrite folder/report.md from folder/results.h5; returns the report's path."""
    folder = Path(folder)
    results = folder / "results.h5"
    if not folder.is_dir():
        raise CfplanError(f"{folder} is not a folder; give the --out folder of an evaluate run")
    if not results.is_file():
        raise CfplanError(f"{folder} holds no results.h5; give the --out folder of an evaluate run")
    report = folder / "report.md"
    command = ""
    if report.is_file():
        try:
            made = MADE_BY.search(report.read_text())
        except UnicodeDecodeError:
            raise CfplanError(f"{report} is not a text report; move it away first") from None
        command = made.group(1) if made else ""
    arrays, family = read_results(results), read_families(results)
    text = report_markdown(arrays, family, command, read_motions(results))
    atomic_write_text(report, text)
    return report
