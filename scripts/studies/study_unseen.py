"""Which model of the unseen keeps safe plans and catches the colliding ones? Plans each
scene from its depth image as `plan --depth` does (the robot masked, the shipped model's
candidates, the first one called safe), once per model of what the camera did not see, and
judges every plan called safe on the true scene (PyBullet's link meshes, densely).

Per model it prints: plans called safe (exit 0), of those truly safe and false successes
(touching the true scene), refusals for unseen space (exit 1 "unverified"), and how many of
those refusals would have been truly safe.

    python scripts/studies/study_unseen.py --scenes S.h5 [--n 40] [--models all] [--k 8]

Make over-the-shoulder scenes with
    cfplan gen-scenes --family mixed --seed 3000 --n 40 --out S.h5 \\
        --set camera.placement=shoulder
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cfplan.api import SHIPPED_MODEL, PlanRequest, plan_from_depth
from cfplan.config import load_config, replace_section
from cfplan.errors import CfplanError
from cfplan.learn.models import load_model
from cfplan.sim.check import recheck_contact
from cfplan.sim.world import SimWorld
from cfplan.storage.camera import CameraFile
from cfplan.storage.scenes import ScenesFile

# name -> verify settings; "free": unseen space counts as free, as before this study
MODELS = {
    "free (this mask, unseen counts as free)": {"unseen": "free"},
    "refuse 0.05 m, behind the arm unseen": {
        "unseen": "refuse",
        "behind_arm": "unseen",
        "unseen_tolerance": 0.05,
    },
    "refuse 0.10 m, behind the arm unseen": {
        "unseen": "refuse",
        "behind_arm": "unseen",
        "unseen_tolerance": 0.10,
    },
    "refuse 0.05 m, behind the arm continues": {
        "unseen": "refuse",
        "behind_arm": "continue",
        "unseen_tolerance": 0.05,
    },
    "refuse 0.10 m, behind the arm continues (default)": {
        "unseen": "refuse",
        "behind_arm": "continue",
        "unseen_tolerance": 0.10,
    },
}


def judge(world: SimWorld, rec, plan) -> dict:
    called_safe = bool(plan.success)
    touches = False
    if plan.reached and not plan.arm_contact:
        touches, _, _ = recheck_contact(world, plan.rollout.q)
    return {
        "called_safe": called_safe,
        "truly_safe": called_safe and not touches,
        "false_success": called_safe and touches,
        "unverified": bool(getattr(plan, "unverified", False)),
        "refused_but_safe": bool(getattr(plan, "unverified", False)) and not touches,
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", type=Path, required=True)
    parser.add_argument("--n", type=int, default=0, help="first N scenes (0: all)")
    parser.add_argument("--models", default="all", help="comma-separated names, or all")
    parser.add_argument("--k", type=int, default=8, help="candidates, as plan --depth")
    parser.add_argument(
        "--before", action="store_true", help="one row, no verify settings (an older cfplan)"
    )
    args = parser.parse_args()
    if args.before:
        MODELS.clear()
        MODELS["this cfplan's defaults"] = {}
    names = list(MODELS) if args.models == "all" else args.models.split(",")
    model = load_model(SHIPPED_MODEL)
    rows = {name: [] for name in names}
    inputs_refused = 0
    t0 = time.perf_counter()
    with ScenesFile(args.scenes) as sf, SimWorld() as world:
        indices = sf.indices[: args.n or None]
        base = load_config(None, [f"perception.voxel_radius={sf.config.perception.voxel_radius}"])
        for k in indices:
            rec = sf.read(k)
            h, w = rec.depth.shape
            camera = CameraFile(w, h, rec.intrinsics, 0.001, rec.base_T_camera)
            world.set_obstacles(rec.primitives)
            for name in names:
                cfg = replace_section(base, "verify", **MODELS[name]) if MODELS[name] else base
                try:
                    ask = PlanRequest(goal=rec.goal, start_q=rec.start_q, candidates=args.k)
                    plan = plan_from_depth(rec.depth, camera, ask, model, cfg)
                except CfplanError as exc:  # the start touches what is seen, ...
                    if name == names[0]:
                        inputs_refused += 1
                        print(f"scene {k}: refused as input: {exc}")
                    continue
                rows[name].append({"family": rec.family, **judge(world, rec, plan)})
    print(
        f"{len(indices)} scenes of {args.scenes}, {inputs_refused} refused as inputs; "
        f"{time.perf_counter() - t0:.0f} s"
    )
    print(
        "| model | plans | called safe | truly safe | false successes | unseen refusals "
        "| refused but safe |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name in names:
        r = rows[name]
        count = {key: sum(x[key] for x in r) for key in r[0] if key != "family"} if r else {}
        print(
            f"| {name} | {len(r)} | {count.get('called_safe', 0)} | {count.get('truly_safe', 0)} "
            f"| {count.get('false_success', 0)} | {count.get('unverified', 0)} "
            f"| {count.get('refused_but_safe', 0)} |"
        )
    for name in names:
        fams = sorted({x["family"] for x in rows[name]})
        per = ", ".join(
            f"{f} {sum(x['false_success'] for x in rows[name] if x['family'] == f)}/"
            f"{sum(x['called_safe'] for x in rows[name] if x['family'] == f)}"
            for f in fams
        )
        print(f"false successes / called safe per family, {name}: {per}")


if __name__ == "__main__":
    main()
