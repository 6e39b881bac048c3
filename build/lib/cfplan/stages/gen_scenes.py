"""The gen-scenes stage: sample scenes until they are valid, render them, perceive them."""

from __future__ import annotations

from pathlib import Path

from tqdm import tqdm

from cfplan.config import SCENE_SECTIONS, Config, config_to_yaml, sections_yaml
from cfplan.errors import CfplanError
from cfplan.scenes.generate import fixed_camera, generate_one
from cfplan.sim.world import SimWorld
from cfplan.storage.guard import check_output
from cfplan.storage.records import SCENES_KIND, SCENES_SCHEMA, RecordWriter
from cfplan.storage.scenes import scene_record

MAX_SCENES = 1_000_000  # per file: ~0.1 MB each at the smoke size, far more at full size


def run(
    cfg: Config,
    n: int,
    seed: int,
    out: str | Path,
    progress: bool = False,
) -> tuple[int, int]:
    """Generate scenes 0..n-1 into `out`, skipping those already committed there (resume).
    Returns (generated now, already present)."""
    if not 1 <= n <= MAX_SCENES:
        raise CfplanError(f"--n must be between 1 and {MAX_SCENES:,}, got {n}")
    check_output(Path(out), SCENES_KIND, {})
    header = {"scene_config": sections_yaml(cfg, SCENE_SECTIONS), "root_seed": int(seed)}
    stored = {"config": config_to_yaml(cfg)}
    with RecordWriter(out, SCENES_KIND, SCENES_SCHEMA, header, stored=stored) as writer:
        done = writer.committed()
        todo = [k for k in range(n) if k not in done]
        camera = fixed_camera(cfg)
        bar = tqdm(
            total=n, initial=n - len(todo), desc="scenes", unit="scene", disable=not progress
        )
        with SimWorld() as world, bar:
            for k in todo:
                generated = generate_one(world, camera, cfg, seed, k)
                datasets, attrs = scene_record(
                    generated.scene,
                    generated.start_ee,
                    generated.image.depth,
                    generated.camera.K,
                    generated.camera.base_T_camera,
                    generated.perception,
                )
                writer.write(k, datasets, attrs)
                bar.update(1)
    return len(todo), n - len(todo)
























