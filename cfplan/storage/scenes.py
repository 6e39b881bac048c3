"""The scenes file schema: what a scene record holds, and reading it back."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from cfplan.config import Config
from cfplan.core.geometry import BOX, CYLINDER, SPHERE, Primitives, clearance
from cfplan.core.validate import has_shape
from cfplan.errors import CfplanError, StoreError
from cfplan.perception.depth import Perception
from cfplan.robot.panda import Q_LOWER, Q_UPPER
from cfplan.scenes.motion import MOTIONS, Mover
from cfplan.scenes.sampling import Scene, straight_line_blocked
from cfplan.storage.records import SCENES_KIND, SCENES_SCHEMA, RecordReader
from cfplan.storage.version import stored_config


@dataclass(frozen=True)
class SceneRecord:
    """One stored scene: depth (H, W) metres, intrinsics (3, 3), base_T_camera (4, 4),
    points (2500, 3), voxels (V, 4), start_q (7,), start_ee (3,), goal (3,), goal_q (7,),
    primitives."""

    index: int
    depth: np.ndarray
    intrinsics: np.ndarray
    base_T_camera: np.ndarray
    points: np.ndarray
    voxels: np.ndarray
    start_q: np.ndarray
    start_ee: np.ndarray
    goal: np.ndarray
    primitives: Primitives
    root_seed: int
    goal_q: np.ndarray  # (7,) the collision-free IK pose at the goal found at generation
    family: str = "paper"
    goal_clearance: float = float("inf")  # m, goal to the nearest primitive surface
    straight_blocked: bool = False  # the straight end-effector segment hits a primitive
    attempts: int = 1  # candidates drawn for this scene (attempts - 1 were rejected)
    mover: Mover | None = None  # an obstacle that moves during the task (scenes.motion)

    def with_voxel_radius(self, radius: float) -> SceneRecord:
        """The scene as perception with voxel spheres of `radius` (m) sees it: the same
        centres (a cell's centroid does not depend on the radius); finer voxels round the
        goal (perception.focus_radius) keep their share of it."""
        voxels = np.array(self.voxels, float, copy=True)
        if len(voxels):
            voxels[:, 3] = radius * (voxels[:, 3] / voxels[:, 3].max())
        return replace(self, voxels=voxels)


def _read_mover(group) -> Mover | None:
    if "mover_t" not in group:
        return None
    kind = str(group.attrs.get("mover_kind", ""))
    return Mover(kind, group["mover_half"][()], group["mover_t"][()], group["mover_p"][()])


def scene_record(
    s: Scene,
    start_ee: np.ndarray,
    depth: np.ndarray,
    intrinsics: np.ndarray,
    base_T_camera: np.ndarray,
    seen: Perception,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Datasets and attributes of one scene record: depth (H, W) m, intrinsics (3, 3),
    base_T_camera (4, 4), start_ee (3,)."""
    datasets = {
        "depth": depth.astype(np.float32),
        "intrinsics": intrinsics,
        "base_T_camera": base_T_camera,
        "points": seen.points,
        "voxels": seen.voxels,
        "start_q": s.start_q,
        "start_ee": start_ee,
        "goal": s.goal,
        "goal_q": s.goal_q,
        "prim_kind": s.primitives.kind,
        "prim_position": s.primitives.position,
        "prim_quaternion": s.primitives.quaternion,
        "prim_size": s.primitives.size,
    }
    attrs = {
        "index": s.index,
        "root_seed": s.seed,
        "n_cloud": seen.n_cloud,
        "family": s.family,
        "goal_clearance": float(clearance(s.goal, s.primitives)[0]),
        "straight_blocked": straight_line_blocked(start_ee, s.goal, s.primitives),
        "attempts": int(s.attempts),
    }
    if s.mover is not None:  # absent from static scenes: their files stay as they were
        datasets.update({"mover_half": s.mover.half, "mover_t": s.mover.t, "mover_p": s.mover.p})
        attrs["mover_kind"] = s.mover.kind
    return datasets, attrs


SCENE_DATASETS = (
    "depth",
    "intrinsics",
    "base_T_camera",
    "points",
    "voxels",
    "start_q",
    "start_ee",
    "goal",
    "goal_q",
    "prim_kind",
    "prim_position",
    "prim_quaternion",
    "prim_size",
)


def check_record(r: SceneRecord, where: str) -> None:
    """StoreError unless every array has its shape and finite values, the joint poses lie
    within the Panda's limits and sizes and radii are positive: a scenes file is an input
    like any other (edited by hand, or written by another program)."""

    def refuse(what: str) -> None:
        raise StoreError(f"{where}: {what}; the file is damaged or not cfplan's: regenerate it")

    shapes = {
        "depth": (-1, -1), "intrinsics": (3, 3), "base_T_camera": (4, 4), "points": (-1, 3),
        "voxels": (-1, 4), "start_q": (7,), "start_ee": (3,), "goal": (3,), "goal_q": (7,),
    }  # fmt: skip
    for name, shape in shapes.items():
        a = getattr(r, name)
        if a.dtype.kind not in "fiu":
            refuse(f"'{name}' holds {a.dtype} values, not real numbers")
        if not has_shape(a, shape):
            refuse(f"'{name}' has shape {a.shape}")
        if not np.isfinite(a).all():
            refuse(f"'{name}' holds NaN or infinite values")
    if r.voxels.size and r.voxels[:, 3].min() <= 0:
        refuse("a voxel radius is not positive")
    for name in ("start_q", "goal_q"):
        q = getattr(r, name)
        if np.any(q < Q_LOWER) or np.any(q > Q_UPPER):
            refuse(f"'{name}' lies outside the Panda's joint limits")
    if r.mover is not None:
        m = r.mover
        shapes_ok = has_shape(m.half, (3,)) and has_shape(m.p, (-1, 3)) and m.t.shape == (len(m.p),)
        if not shapes_ok or len(m.t) < 2 or m.kind not in MOTIONS:
            refuse("its moving obstacle is malformed")
        if not (np.isfinite(m.t).all() and np.isfinite(m.p).all() and np.all(m.half > 0)):
            refuse("its moving obstacle holds values that are not finite or positive")
        if np.any(np.diff(m.t) < 0):
            refuse("its moving obstacle's times do not increase")
    p = r.primitives
    n = len(p.kind)
    parts = {"position": (n, 3), "quaternion": (n, 4), "size": (n, 3)}
    for name, shape in parts.items():
        a = np.asarray(getattr(p, name))
        if a.shape != shape or a.dtype.kind not in "fiu" or not np.isfinite(a).all():
            refuse(f"primitive '{name}' is not {shape[0]} x {shape[1]} finite numbers")
    if n and not np.isin(p.kind, KINDS).all():
        refuse("a primitive has an unknown kind")
    used = np.array([3, 1, 2])[np.clip(p.kind, 0, 2)]  # box: 3 half extents, sphere: radius,
    if n and np.any((p.size <= 0) & (np.arange(3) < used[:, None])):  # cylinder: r, half length
        refuse("a primitive's size is not positive")
    if n and np.abs(np.linalg.norm(p.quaternion, axis=1) - 1).max() > 1e-3:
        refuse("a primitive's quaternion is not of unit length")


KINDS = (BOX, SPHERE, CYLINDER)


class ScenesFile:
    """A scenes.h5 opened for reading."""

    def __init__(self, path: str | Path):
        self.reader = RecordReader(path, SCENES_KIND, SCENES_SCHEMA)
        self.path = self.reader.path
        self.config: Config = stored_config(self.reader.attrs["config"], self.path)

    @property
    def indices(self) -> list[int]:
        return self.reader.indices

    def require_voxel_radius(self, cfg: Config, what: str) -> None:
        """CfplanError unless cfg's perception.voxel_radius is the one these scenes were
        perceived with: `what` (labels, a tuned vector) is searched on the voxels as
        generated, and must say so in its config."""
        stored, asked = self.config.perception.voxel_radius, cfg.perception.voxel_radius
        if stored != asked:
            raise CfplanError(
                f"{self.path} holds voxels of radius {stored} m, the config asks {asked} m: "
                f"{what} are searched on the voxels as generated; give --set "
                f"perception.voxel_radius={stored}"
            )

    @property
    def fingerprint(self) -> str:
        """Identity of the file's contents (the config sections that make scenes, and the
        root seed), not of its path."""
        h = hashlib.sha256()
        h.update(str(self.reader.attrs["scene_config"]).encode())
        h.update(str(int(self.reader.attrs["root_seed"])).encode())
        return h.hexdigest()[:16]

    def __len__(self) -> int:
        return len(self.reader)

    def read(self, index: int) -> SceneRecord:
        g = self.reader.group(index)
        missing = [name for name in SCENE_DATASETS if name not in g]
        if missing:
            raise StoreError(
                f"{self.path} scene {index} lacks the dataset '{missing[0]}': the file is "
                "damaged; regenerate it"
            )
        prims = Primitives(
            g["prim_kind"][()], g["prim_position"][()], g["prim_quaternion"][()], g["prim_size"][()]
        )
        record = SceneRecord(
            index=index,
            depth=g["depth"][()],
            intrinsics=g["intrinsics"][()],
            base_T_camera=g["base_T_camera"][()],
            points=g["points"][()],
            voxels=g["voxels"][()],
            start_q=g["start_q"][()],
            start_ee=g["start_ee"][()],
            goal=g["goal"][()],
            primitives=prims,
            root_seed=int(g.attrs["root_seed"]),
            goal_q=g["goal_q"][()],
            family=str(g.attrs["family"]),
            goal_clearance=float(g.attrs["goal_clearance"]),
            straight_blocked=bool(g.attrs["straight_blocked"]),
            attempts=int(g.attrs["attempts"]),
            mover=_read_mover(g),
        )
        check_record(record, f"{self.path} scene {index}")
        return record

    def close(self) -> None:
        self.reader.close()

    def __enter__(self) -> ScenesFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
