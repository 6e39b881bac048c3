"""Make docs/gallery.png: one generated scene per family, as its own camera saw it.

    python scripts/tools/make_gallery.py [--seed 11] [--out docs/gallery.png]

Scene 0 of `cfplan gen-scenes --family F --seed SEED` (default config) for every family,
rendered from the scene's camera with the start pose of the arm and the goal drawn as a red
ball; the title gives the goal's distance to the nearest surface and whether the straight
end-effector line to it is blocked.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pybullet  # noqa: E402

from cfplan.config import FAMILIES, load_config  # noqa: E402
from cfplan.core.geometry import clearance  # noqa: E402
from cfplan.scenes.generate import fixed_camera, generate_one  # noqa: E402
from cfplan.scenes.sampling import straight_line_blocked  # noqa: E402
from cfplan.sim.camera import Camera  # noqa: E402
from cfplan.sim.world import SimWorld  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "gallery.png")
    args = parser.parse_args()
    fig, axes = plt.subplots(2, 4, figsize=(20, 8.2))  # one panel per family
    with SimWorld() as world:
        for ax, family in zip(axes.flat, FAMILIES, strict=True):
            cfg = load_config(None, [f"scenes.family={family}"])
            made = generate_one(world, fixed_camera(cfg), cfg, args.seed, 0)
            scene, camera = made.scene, made.camera
            world.set_obstacles(scene.primitives)
            world.set_q(scene.start_q)
            ball = world.client.createVisualShape(
                pybullet.GEOM_SPHERE, radius=0.02, rgbaColor=[0.9, 0.1, 0.1, 1]
            )
            marker = world.client.createMultiBody(0.0, -1, ball, scene.goal.tolist())
            image = Camera.from_record(
                camera.width,
                camera.height,
                camera.K,
                camera.base_T_camera,
                camera.near,
                camera.far,
            ).render(world)
            world.client.removeBody(marker)
            blocked = straight_line_blocked(made.start_ee, scene.goal, scene.primitives)
            gap = clearance(scene.goal, scene.primitives)[0]
            ax.imshow(image.rgb)
            ax.set_title(
                f"{family}: {len(scene.primitives)} primitives, goal {gap * 100:.1f} cm from a "
                f"surface{chr(10) + 'straight line blocked' if blocked else ''}",
                fontsize=10,
            )
            ax.axis("off")
    fig.suptitle(f"cfplan gen-scenes --family F --seed {args.seed}: scene 0, its own camera")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=80)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
