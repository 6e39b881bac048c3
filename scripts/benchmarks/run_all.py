"""Run the project's benchmarks at their default sizes and print one figures table: each
benchmark's command, its wall time, and the table it printed (percentiles with units).

    python scripts/benchmarks/run_all.py [--only perception,plan] [--out FIGURES.md]

The order is cheapest first. A benchmark that fails is reported with its exit code and the
last lines it wrote; the others still run. docs/benchmarks.md holds the dated figures.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCHMARKS = {  # name -> arguments (defaults sized for a 2-core machine)
    "perception": [],
    "plan": ["--model", "shipped", "--candidates", "8", "--pick", "first"],
    "timing": ["--n", "30"],
    "arm": [],
    "rollout": [],
    "gen_scenes": [],
    "train": [],
    "label": [],
}


def run_one(name: str, args: list[str]) -> tuple[str, float, int, str]:
    command = [sys.executable, str(HERE / f"bench_{name}.py"), *args]
    t0 = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    shown = done.stdout if done.returncode == 0 else (done.stdout + done.stderr)[-2000:]
    rel = " ".join(["python", f"scripts/benchmarks/bench_{name}.py", *args])
    return rel, time.perf_counter() - t0, done.returncode, shown.strip()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    names = ", ".join(BENCHMARKS)
    parser.add_argument("--only", default="", help=f"comma-separated names: {names}")
    parser.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = parser.parse_args()
    names = [n for n in args.only.split(",") if n] or list(BENCHMARKS)
    unknown = sorted(set(names) - set(BENCHMARKS))
    if unknown:
        parser.error(f"unknown benchmark {unknown[0]}; known: {', '.join(BENCHMARKS)}")
    sections, failed = [], 0
    for name in names:
        command, seconds, code, text = run_one(name, BENCHMARKS[name])
        failed += code != 0
        status = "" if code == 0 else f", exit {code}"
        sections.append(f"### {name}\n`{command}` ({seconds:.0f} s{status})\n\n```\n{text}\n```\n")
        print(sections[-1], flush=True)
    if args.out is not None:
        args.out.write_text(time.strftime("Measured %Y-%m-%d\n\n") + "\n".join(sections))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
