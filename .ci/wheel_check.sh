#!/usr/bin/env bash
# The package as a user installs it: build the wheel, install it with its core dependencies
# only (no torch, pybullet, ompl, dask, matplotlib) in a fresh venv, and plan the shipped
# example from outside the checkout, by the CLI and by the Python API.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
PYTHON="${PYTHON:-$(command -v python3.11 || command -v python3)}"
# built from a copy of the tracked files: setuptools leaves build/ where it builds
mkdir "$WORK/src"
(cd "$ROOT" && git ls-files -z | xargs -0 tar -cf - --) | tar -xf - -C "$WORK/src"
"$ROOT/.venv/bin/python" -m pip wheel -q --no-deps --no-build-isolation -w "$WORK/dist" "$WORK/src"
"$PYTHON" -m venv "$WORK/venv"
"$WORK/venv/bin/python" -m pip install -q --upgrade "pip>=26"
"$WORK/venv/bin/python" -m pip install -q "$WORK"/dist/cfplan-*.whl
cd "$WORK"
"$WORK/venv/bin/python" - <<'PY'
import importlib.util, sys
for heavy in ("torch", "pybullet", "ompl", "dask", "matplotlib", "hebo"):
    assert importlib.util.find_spec(heavy) is None, f"{heavy} came with the core install"
import cfplan, yaml
from cfplan.api import EXAMPLES
assert "site-packages" in cfplan.__file__, cfplan.__file__
camera = cfplan.read_camera(EXAMPLES / "camera_0.yaml")
task = yaml.safe_load((EXAMPLES / "task_0.yaml").read_text())
plan = cfplan.DepthPlanner.load().plan(
    cfplan.read_depth(EXAMPLES / "depth_0.png", camera), camera, task["goal"], task["start_q"]
)
print("API:", plan.verdict())
assert plan.success, plan.verdict()
PY
EX="$("$WORK/venv/bin/python" -c 'from cfplan.api import EXAMPLES; print(EXAMPLES)')"
task() { "$WORK/venv/bin/python" -c "import yaml,sys; print(*yaml.safe_load(open(sys.argv[1]))[sys.argv[2]])" "$EX/task_0.yaml" "$1"; }
"$WORK/venv/bin/cfplan" plan --depth "$EX/depth_0.png" --camera "$EX/camera_0.yaml" \
  --goal $(task goal) --start-q $(task start_q) --out "$WORK/plan"
test -s "$WORK/plan/trajectory.csv" && test -s "$WORK/plan/summary.json"
echo "wheel check: installed outside the checkout, planned the example (CLI and API)"
