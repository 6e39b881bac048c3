import subprocess
import sys

import h5py
import pytest

from tests.conftest import SMOKE, run_cli

pytestmark = pytest.mark.slow  # subprocesses, HEBO or Dask: make test-all


def assert_one_line_error(proc, needle):
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error:") and needle in lines[0], lines[0]
    assert "Traceback" not in proc.stderr


def test_help_lists_subcommands():
    proc = run_cli("--help")
    assert proc.returncode == 0
    assert "gen-scenes" in proc.stdout and "show-scene" in proc.stdout


def test_the_fast_exit_flushes_output_and_runs_exit_handlers():
    """console() skips the interpreter's teardown: what was printed still arrives through a
    pipe, the atexit handlers still run, and the exit status is main's."""
    code = (
        "import atexit, sys; atexit.register(lambda: print('handler ran'));"
        "sys.argv = ['cfplan', *sys.argv[1:]]; from cfplan.cli import console; console()"
    )
    ok = subprocess.run([sys.executable, "-c", code, "--help"], capture_output=True, text=True)
    assert ok.returncode == 0 and "gen-scenes" in ok.stdout and "handler ran" in ok.stdout
    bad = subprocess.run([sys.executable, "-c", code, "plan"], capture_output=True, text=True)
    assert_one_line_error(bad, "--out")
    assert "handler ran" in bad.stdout


def test_gen_scenes_and_show_scene(tmp_path):
    out = tmp_path / "s.h5"
    proc = run_cli(
        "gen-scenes", "--n", "1", "--seed", "3", "--out", str(out), "--config", str(SMOKE)
    )
    assert proc.returncode == 0, proc.stderr
    png = tmp_path / "s.png"
    proc = run_cli("show-scene", str(out), "--index", "0", "--out", str(png))
    assert proc.returncode == 0, proc.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--set", "camera.widht=3"], "unknown config key 'camera.widht'"),
        (["--n", "0"], "--n must be between 1 and"),
        (["--n", "99999999999999999999"], "--n must be between 1 and"),
        (["--out", "/nonexistent_dir/x.h5"], "does not exist"),
    ],
)
def test_gen_scenes_bad_input(tmp_path, args, needle):
    base = {"--n": "1", "--out": str(tmp_path / "x.h5")}
    for flag, value in zip(args[::2], args[1::2], strict=True):
        base[flag] = value
    flat = [item for pair in base.items() for item in pair]
    extra = args if args[0] == "--set" else []
    proc = run_cli("gen-scenes", *flat, *extra, "--config", str(SMOKE))
    assert_one_line_error(proc, needle)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["gen-scenes"], "Missing option '--n'"),
        (["gen-scenes", "--n", "x", "--out", "x.h5"], "Invalid value for '--n'"),
        (["nosuch"], "No such command"),
    ],
)
def test_usage_errors_are_one_line(args, needle):
    assert_one_line_error(run_cli(*args), needle)


def test_show_scene_bad_input(tmp_path, smoke_scenes):
    plain = tmp_path / "plain.h5"
    with h5py.File(plain, "w") as f:
        f["x"] = 1
    assert_one_line_error(
        run_cli("show-scene", str(plain), "--out", str(tmp_path / "a.png")), "not a cfplan file"
    )
    assert_one_line_error(
        run_cli("show-scene", str(smoke_scenes), "--index", "9", "--out", str(tmp_path / "a.png")),
        "has no scene 9",
    )
    assert_one_line_error(run_cli("show-scene", str(tmp_path / "none.h5")), "not found")


def test_gen_scenes_does_not_clobber_a_foreign_file(tmp_path):
    foreign = tmp_path / "keep.h5"
    with h5py.File(foreign, "w") as f:
        f["precious"] = [1, 2, 3]
    proc = run_cli("gen-scenes", "--n", "1", "--out", str(foreign), "--config", str(SMOKE))
    assert_one_line_error(proc, "HDF5 file of another program")
    with h5py.File(foreign, "r") as f:
        assert list(f["precious"][()]) == [1, 2, 3]


def test_plan_writes_outputs_and_is_byte_identical(tmp_path, smoke_scenes):
    outs = []
    for k in range(2):
        out = tmp_path / f"plan{k}"
        proc = run_cli("plan", "--scenes", str(smoke_scenes), "--index", "1", "--out", str(out))
        assert proc.returncode == 0, proc.stderr
        outs.append(out)
    a, b = ((o / "trajectory.csv").read_bytes() for o in outs)
    assert a == b
    header = a.splitlines()[0].decode()
    assert header == ",".join(
        ["t", *(f"{p}{i}" for p in ("q", "dq", "ddq") for i in range(1, 8))] + ["x", "y", "z"]
    )
    import json

    summary = json.loads((outs[0] / "summary.json").read_text())
    for key in (
        "success",
        "contact",
        "final_distance",
        "J",
        "cost_terms",
        "path_length",
        "min_clearance",
        "planning_wall_time_s",
    ):
        assert key in summary
    assert (outs[0] / "trajectory.png").read_bytes()[:4] == b"\x89PNG"


def test_plan_bad_input(tmp_path, smoke_scenes):
    out = str(tmp_path / "p")
    assert_one_line_error(
        run_cli("plan", "--scenes", str(smoke_scenes), "--index", "7", "--out", out),
        "has no scene 7",
    )
    assert_one_line_error(
        run_cli("plan", "--scenes", str(tmp_path / "no.h5"), "--out", out), "not found"
    )
    short = tmp_path / "short.yaml"
    short.write_text("gains: [1, 2, 3]\n")
    assert_one_line_error(
        run_cli("plan", "--scenes", str(smoke_scenes), "--gains", str(short), "--out", out),
        "36 entries",
    )
    negative = tmp_path / "neg.yaml"
    negative.write_text("gains: [" + ", ".join(["1"] * 20 + ["-1"] + ["1"] * 15) + "]\n")
    assert_one_line_error(
        run_cli("plan", "--scenes", str(smoke_scenes), "--gains", str(negative), "--out", out),
        "k_cf[6] is negative",
    )
