"""plan --depth on the shipped examples, and its bad inputs."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from cfplan.config import load_config
from cfplan.stages.gen_scenes import run as generate_scenes
from tests.conftest import ROOT, run_cli

pytestmark = pytest.mark.slow  # subprocesses, HEBO or Dask: make test-all

EXAMPLES = ROOT / "cfplan" / "assets" / "examples"


def task(k: int) -> dict:
    return yaml.safe_load((EXAMPLES / f"task_{k}.yaml").read_text())


def depth_args(k: int, depth=None, camera=None, goal=None):
    t = task(k)
    return [
        "plan",
        "--depth",
        str(depth or EXAMPLES / f"depth_{k}.png"),
        "--camera",
        str(camera or EXAMPLES / f"camera_{k}.yaml"),
        "--goal",
        *map(str, goal if goal is not None else t["goal"]),
        "--start-q",
        *map(str, t["start_q"]),
    ]


def final_xyz(folder: Path) -> np.ndarray:
    last = (folder / "trajectory.csv").read_text().strip().splitlines()[-1]
    return np.array([float(v) for v in last.split(",")[-3:]])


@pytest.fixture(scope="module")
def example_scenes(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("ex") / "scenes.h5"
    generate_scenes(load_config(), 2, 3, path)  # what scripts/tools/make_examples.py rendered
    return path


@pytest.mark.parametrize("k", [0, 1])
def test_depth_plan_reproduces_the_scene_plan(k, tmp_path, example_scenes):
    from_depth = run_cli(*depth_args(k), "--gains", "default", "--out", str(tmp_path / "d"))
    assert from_depth.returncode == 0, from_depth.stderr
    from_scene = run_cli(
        "plan", "--scenes", str(example_scenes), "--index", str(k), "--out", str(tmp_path / "s")
    )
    assert from_scene.returncode == 0, from_scene.stderr
    gap = np.linalg.norm(final_xyz(tmp_path / "d") - final_xyz(tmp_path / "s"))
    assert gap < 0.02, gap
    assert np.linalg.norm(final_xyz(tmp_path / "d") - np.array(task(k)["goal"])) < 0.03


def err(proc, needle):
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0], proc.stderr


def test_bad_images(tmp_path):
    corrupt = tmp_path / "corrupt.png"
    corrupt.write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    err(run_cli(*depth_args(0, depth=corrupt), "--out", str(tmp_path)), "not a readable PNG")
    eight = tmp_path / "eight.png"
    Image.fromarray(np.full((480, 640), 100, np.uint8)).save(eight)
    err(run_cli(*depth_args(0, depth=eight), "--out", str(tmp_path)), "16-bit PNG")
    small = tmp_path / "small.png"
    Image.fromarray(np.full((240, 320), 1000, np.uint16)).save(small)
    err(run_cli(*depth_args(0, depth=small), "--out", str(tmp_path)), "but the camera says")
    zeros = tmp_path / "zeros.png"
    Image.fromarray(np.zeros((480, 640), np.uint16)).save(zeros)
    err(run_cli(*depth_args(0, depth=zeros), "--out", str(tmp_path)), "no valid depth")
    nan = tmp_path / "nan.npy"
    np.save(nan, np.full((480, 640), np.nan, np.float32))
    err(run_cli(*depth_args(0, depth=nan), "--out", str(tmp_path)), "no valid depth")


def test_bad_camera_goal_and_model(tmp_path):
    cam = yaml.safe_load((EXAMPLES / "camera_0.yaml").read_text())
    del cam["fx"]
    broken = tmp_path / "cam.yaml"
    broken.write_text(yaml.safe_dump(cam))
    err(run_cli(*depth_args(0, camera=broken), "--out", str(tmp_path)), "lacks key 'fx'")
    err(
        run_cli(*depth_args(0, goal=[5.0, 0.0, 0.5]), "--out", str(tmp_path)),
        "outside the perceived workspace",
    )
    # A goal on the desk's or wall's seen surface: inside an obstacle voxel.
    inside = _a_voxel_centre(tmp_path)
    err(run_cli(*depth_args(0, goal=inside), "--out", str(tmp_path)), "inside an obstacle voxel")
    import torch

    other = tmp_path / "other.pt"
    torch.save({"kind": "cfplan.model", "schema_version": 42}, other)
    err(run_cli(*depth_args(0), "--model", str(other), "--out", str(tmp_path)), "schema version 42")


def _a_voxel_centre(tmp_path) -> list[float]:
    from cfplan.perception.depth import perceive
    from cfplan.storage.camera import read_camera, read_depth

    cam = read_camera(EXAMPLES / "camera_0.yaml")
    depth = read_depth(EXAMPLES / "depth_0.png", cam)
    seen = perceive(
        depth, cam.K, cam.base_T_camera, load_config().perception, np.random.default_rng(0)
    )
    ws = load_config().planner.workspace
    inside = np.all(
        (seen.voxels[:, :3] > np.array(ws.lo)) & (seen.voxels[:, :3] < np.array(ws.hi)), axis=1
    )
    return seen.voxels[inside][0, :3].tolist()


def post_in_the_forearms_sweep(tmp_path: Path) -> tuple[Path, Path, list[str]]:
    """A depth image (16-bit PNG) and camera file of a post that the end effector's straight
    path passes under while the forearm sweeps through it; the task as CLI arguments."""
    from cfplan.core.geometry import BOX, make_primitive
    from cfplan.robot import kinematics as kin
    from cfplan.sim.camera import Camera
    from cfplan.sim.world import SimWorld
    from cfplan.storage.camera import write_camera, write_depth_png

    cfg = load_config()
    start = np.array([-0.7, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
    end = start.copy()
    end[0] = 0.7
    camera = Camera.from_config(cfg.camera)
    with SimWorld() as world:
        world.set_obstacles(make_primitive(BOX, (0.3, 0.0, 0.72), (0.02, 0.02, 0.16)))
        world.set_q(start)
        image = camera.render(world)
    depth, cam = tmp_path / "post.png", tmp_path / "post.yaml"
    write_depth_png(depth, image.depth, 0.001)
    write_camera(cam, camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    task = ["--goal", *map(str, kin.ee_position(end)), "--start-q", *map(str, start)]
    return depth, cam, task


# the synthetic image shows the post and nothing else (0.3 % of its pixels)
ONLY_THE_POST = ["--set", "perception.min_valid_share=0"]


def test_plan_depth_exits_1_when_the_arm_would_touch_what_it_sees(tmp_path):
    depth, cam, task = post_in_the_forearms_sweep(tmp_path)
    point_only = ["--gains", "default", *ONLY_THE_POST]
    point_only += ["--set", "planner.arm_aware=false", "--set", "rollout.arm_avoidance=false"]
    point_only += ["--set", "verify.guide=never"]  # no sampler's path to fall back on
    out = tmp_path / "point"
    proc = run_cli(
        "plan", "--depth", str(depth), "--camera", str(cam), *task, "--out", str(out), *point_only
    )
    assert proc.returncode == 1, proc.stderr
    assert proc.stdout.startswith("unsafe: panda_link"), proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["arm_contact"] is True and summary["success"] is False
    assert summary["arm_clearance_min"] < 0
    assert summary["first_contact_link"].startswith("panda_link")
    assert summary["first_contact_time_s"] > 0
    safe = tmp_path / "arm"
    proc = run_cli(
        "plan",
        "--depth",
        str(depth),
        "--camera",
        str(cam),
        *task,
        "--gains",
        "default",
        *ONLY_THE_POST,
        "--out",
        str(safe),
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((safe / "summary.json").read_text())
    assert summary["success"] is True and summary["arm_contact"] is False
    assert summary["arm_clearance_min"] > 0


def test_without_model_or_gains_the_shipped_model_plans(tmp_path):
    from cfplan.api import SHIPPED_MODEL

    out = tmp_path / "shipped"
    proc = run_cli(*depth_args(0), "--candidates", "8", "--pick", "first", "--out", str(out))
    assert proc.returncode in (0, 1), proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["gains_source"] == str(SHIPPED_MODEL)
    assert 1 <= len(summary["candidates"]) <= 8
    # pick first: planning stopped at the first safe candidate
    safe = [c["safe_success"] for c in summary["candidates"]]
    assert safe.count(True) <= 1 and (not any(safe) or safe[-1])


@pytest.mark.slow
def test_where_the_fields_plan_touches_the_guides_path_is_checked_and_handed_on(tmp_path):
    """verify.guide (auto: fallback, OMPL installed): the point-only field's path touches the
    post, so RRT-Connect plans a guide on the same map; following it without the arm's
    dampers touches too, and the guide's own path, checked like any candidate, is handed
    on. One plan per process: the same guide, the same trajectory, every run."""
    depth, cam, task = post_in_the_forearms_sweep(tmp_path)
    point_only = ["--gains", "default", *ONLY_THE_POST, "--no-picture"]
    point_only += ["--set", "planner.arm_aware=false", "--set", "rollout.arm_avoidance=false"]
    runs = []
    for name in ("first", "again"):
        out = tmp_path / name
        args = ["--depth", str(depth), "--camera", str(cam), *task, "--out", str(out)]
        proc = run_cli("plan", *args, *point_only)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        summary = json.loads((out / "summary.json").read_text())
        assert summary["guide"] == "fallback" and summary["success"] is True
        tried = [(c["guided"], c["guide_path"], c["safe_success"]) for c in summary["candidates"]]
        assert tried[0] == (False, False, False) and tried[-1] == (True, True, True)
        assert summary["timings"]["guide_s"] > 0
        runs.append((out / "trajectory.csv").read_text())
    assert runs[0] == runs[1]
