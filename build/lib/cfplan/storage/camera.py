"""Reading a real (or rendered) depth image and its camera file for `plan --depth`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from cfplan.core.validate import finite_vector, positive_integer, positive_number, rigid_transform
from cfplan.errors import CfplanError
from cfplan.storage.atomic import atomic_write, atomic_write_text

CAMERA_KEYS = ("width", "height", "fx", "fy", "cx", "cy", "depth_scale", "base_T_camera")


@dataclass(frozen=True)
class CameraFile:
    """width, height (pixels); K (3, 3); depth_scale (metres per PNG unit: 0.001 for the
    RealSense millimetre convention); base_T_camera (4, 4), optical frame."""

    width: int
    height: int
    K: np.ndarray
    depth_scale: float
    base_T_camera: np.ndarray

    def __post_init__(self) -> None:
        """The checks read_camera makes, for a camera built in code (the Python API)."""
        positive_integer(self.width, "camera width")
        positive_integer(self.height, "camera height")
        try:
            K = np.asarray(self.K, float)
        except (TypeError, ValueError):
            raise CfplanError("camera K must be a 3x3 matrix of numbers") from None
        if K.shape != (3, 3) or not np.isfinite(K).all():
            raise CfplanError(f"camera K must be a 3x3 matrix of finite numbers, got {K.shape}")
        focal_length(K[0, 0], "camera fx")
        focal_length(K[1, 1], "camera fy")
        depth_unit(self.depth_scale, "camera depth_scale")
        rigid_transform(self.base_T_camera, "camera base_T_camera")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "base_T_camera", np.asarray(self.base_T_camera, float))


MAX_FOCAL = 1e6  # pixels: beyond this (or below 1) a focal length is a typo, not a lens


def focal_length(value, what: str) -> float:
    f = positive_number(value, what)
    if not 1.0 <= f <= MAX_FOCAL:
        raise CfplanError(f"{what} must lie in [1, {MAX_FOCAL:g}] pixels, got {value!r}")
    return f


def depth_unit(value, what: str) -> float:
    scale = positive_number(value, what)
    if not 1e-6 <= scale <= 1.0:
        raise CfplanError(f"{what} must lie in [1e-6, 1] metres per unit, got {value!r}")
    return scale


def read_camera(path: str | Path) -> CameraFile:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except UnicodeDecodeError:
        raise CfplanError(f"camera file {path} is not text (a binary file?)") from None
    except OSError as exc:
        raise CfplanError(f"cannot read camera file {path}: {exc.strerror}") from None
    except yaml.YAMLError:
        raise CfplanError(f"camera file {path} is not valid YAML") from None
    if not isinstance(data, dict):
        raise CfplanError(
            f"camera file {path} must be a mapping with keys {', '.join(CAMERA_KEYS)}"
        )
    missing = [k for k in CAMERA_KEYS if k not in data]
    if missing:
        raise CfplanError(f"camera file {path} lacks key '{missing[0]}'")
    where = f"camera file {path}"
    width = positive_integer(data["width"], f"{where}: width")
    height = positive_integer(data["height"], f"{where}: height")
    fx = focal_length(data["fx"], f"{where}: fx")
    fy = focal_length(data["fy"], f"{where}: fy")
    cx, cy = finite_vector([data["cx"], data["cy"]], 2, f"{where}: cx, cy")
    scale = depth_unit(data["depth_scale"], f"{where}: depth_scale")
    T = rigid_transform(data["base_T_camera"], f"{where}: base_T_camera")
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], float)
    cam = CameraFile(width, height, K, scale, T)
    return cam


def write_camera(
    path: str | Path,
    width: int,
    height: int,
    K: np.ndarray,
    depth_scale: float,
    base_T_camera: np.ndarray,
) -> None:
    data = {
        "width": int(width),
        "height": int(height),
        "fx": float(K[0, 0]),
        "fy": float(K[1, 1]),
        "cx": float(K[0, 2]),
        "cy": float(K[1, 2]),
        "depth_scale": float(depth_scale),
        "base_T_camera": [[float(v) for v in row] for row in base_T_camera],
    }
    atomic_write_text(path, yaml.safe_dump(data, sort_keys=False))


def read_depth(path: str | Path, camera: CameraFile) -> np.ndarray:
    """Metric depth (H, W) float32 from a 16-bit PNG (units of depth_scale) or a float .npy
    in metres; refuses 8-bit images, a size other than the camera's and empty images."""
    path = Path(path)
    if not path.exists():
        raise CfplanError(f"depth image not found: {path}")
    if path.suffix.lower() == ".npy":
        try:
            depth = np.load(path, allow_pickle=False)
        except (OSError, ValueError):
            raise CfplanError(f"{path} is not a readable .npy depth array") from None
    else:
        depth = _read_png(path) * np.float32(camera.depth_scale)
    return checked_depth(depth, camera, str(path))


def checked_depth(depth, camera: CameraFile, what: str = "depth") -> np.ndarray:
    """Metric depth (H, W) float32 with 0 where no return, from an array of real numbers of
    the camera's size; CfplanError naming `what` otherwise."""
    if not isinstance(camera, CameraFile):
        raise CfplanError(
            f"camera must be a CameraFile (cfplan.read_camera), got {type(camera).__name__}"
        )
    if not isinstance(depth, np.ndarray) or depth.dtype.kind not in "fiu":
        kind = depth.dtype if isinstance(depth, np.ndarray) else type(depth).__name__
        raise CfplanError(f"{what}: a depth image is an array of real numbers, got {kind}")
    if depth.ndim != 2:
        raise CfplanError(f"{what}: a depth image has one channel, got shape {depth.shape}")
    if depth.shape != (camera.height, camera.width):
        raise CfplanError(
            f"{what} is {depth.shape[1]} x {depth.shape[0]} but the camera says "
            f"{camera.width} x {camera.height}"
        )
    depth = depth.astype(np.float32)
    valid = np.isfinite(depth) & (depth > 0)
    if not valid.any():
        raise CfplanError(f"{what} holds no valid depth (all zero or NaN)")
    return np.where(valid, depth, 0).astype(np.float32)


def _read_png(path: Path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            im.load()
            mode = im.mode
            arr = np.asarray(im)
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError):
        raise CfplanError(f"{path} is not a readable PNG image") from None
    if mode not in ("I;16", "I;16B", "I;16L", "I") or arr.dtype == np.uint8:
        raise CfplanError(
            f"{path} is a {mode} image; depth must be a 16-bit PNG (e.g. millimetres) "
            "or a float .npy in metres"
        )
    return arr.astype(np.float32)


def write_depth_png(path: str | Path, depth_m: np.ndarray, depth_scale: float) -> None:
    """Depth in metres -> 16-bit PNG in units of depth_scale (0 = no return)."""
    from PIL import Image

    units = np.clip(np.round(depth_m / depth_scale), 0, 65535).astype(np.uint16)
    atomic_write(path, lambda tmp: Image.fromarray(units).save(tmp, format="PNG"))
