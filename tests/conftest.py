"""Shared fixtures: tiny generated scenes, made once per test session."""

from __future__ import annotations

import os

if os.environ.get("PYTEST_XDIST_WORKER"):
    # The workers are the parallelism: one BLAS / OpenMP thread each. Two workers of two
    # threads on two cores spin-wait on each other (a training test 2.8 s alone, 19 s so).
    for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_name, "1")

import subprocess
import sys
import time
from pathlib import Path

import pytest

from cfplan.config import load_config
from cfplan.stages.gen_scenes import run as generate_scenes
from tests import scheduling

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "configs" / "smoke.yaml"


@pytest.hookimpl(optionalhook=True)  # a hook of pytest-xdist's, absent without it
def pytest_xdist_make_scheduler(config, log):
    if config.getoption("dist") == "loadfile":
        return scheduling.make_scheduler(config, log)
    return None


@pytest.fixture(scope="session")
def smoke_cfg():
    return load_config(SMOKE)


@pytest.fixture(scope="module")
def world():
    """A simulator world, one per test module (its obstacles are the module's to set)."""
    from cfplan.sim.world import SimWorld

    with SimWorld() as w:
        yield w


@pytest.fixture(scope="session")
def smoke_scenes(tmp_path_factory, smoke_cfg) -> Path:
    """Four smoke scenes, seed 123."""
    path = tmp_path_factory.mktemp("scenes") / "scenes.h5"
    generate_scenes(smoke_cfg, 4, 123, path)
    return path


@pytest.fixture(scope="session")
def smoke_labelled(tmp_path_factory, smoke_cfg, smoke_scenes):
    """The four smoke scenes labelled with 4 evaluations each, and the config used."""
    from cfplan.config import replace_section
    from cfplan.label.run import LabelRequest
    from cfplan.stages import label

    cfg = replace_section(smoke_cfg, "label", evals=4, batch=4)
    out = tmp_path_factory.mktemp("labels") / "labels.h5"
    label.run(LabelRequest(scenes=smoke_scenes, out=out), cfg)
    return smoke_scenes, out, cfg


@pytest.fixture(scope="session")
def smoke_model(tmp_path_factory, smoke_labelled):
    """A checkpoint trained for two epochs on the labelled smoke scenes."""
    from cfplan.config import replace_section
    from cfplan.stages import train

    scenes, labels, cfg = smoke_labelled
    cfg = replace_section(cfg, "train", epochs=2, batch=2)
    out = tmp_path_factory.mktemp("model") / "model.pt"
    report = train.run(train.TrainRequest(scenes=scenes, labels=labels, out=out, device="cpu"), cfg)
    return out, report, cfg


def run_python(code: str) -> None:
    """Run `code` in a fresh interpreter from the repository root; it must exit 0 (what a
    fresh process imports is what such tests check)."""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr


def run_cli(*args: str) -> subprocess.CompletedProcess:
    """Run the real console entry point in a subprocess."""
    return subprocess.run(
        [sys.executable, "-c", "from cfplan.cli import console; console()", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )


def session_members(session: int) -> list[int]:
    """Pids of the live processes in a session (children keep it when reparented)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z" and int(fields[3]) == session:
            pids.append(int(stat.parent.name))
    return pids


def no_process_left(session: int, within: float) -> bool:
    deadline = time.time() + within
    while session_members(session):
        if time.time() > deadline:
            return False
        time.sleep(0.1)
    return True


def drive_loop(world, loop, cfg, ticks: int, on_tick=None):
    """Drive a closed loop (control.reactive's step interface, already reset) in the
    simulator as a robot program does: each tick a frame rendered from cfg's camera with the
    arm where it is, one step, the arm moved to the command's end, until "reached". Returns
    (the commands, whether any commanded target touched the scene as it was then)."""
    from cfplan.sim.camera import Camera
    from cfplan.storage.camera import CameraFile

    camera = Camera.from_config(cfg.camera)
    frames = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    q, commands, touched = loop.limiter.q.copy(), [], False
    for k in range(ticks):
        if on_tick is not None:
            on_tick(k)
        world.set_q(q)
        command = loop.step(camera.render(world).depth, frames, q, k * cfg.planner.tick)
        commands.append(command)
        touched |= any(world.contact_at(target) for target in command.q_path)
        q = command.q
        if command.status == "reached":
            break
    return commands, touched
