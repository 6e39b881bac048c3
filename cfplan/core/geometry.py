"""Primitives, rigid transforms and point-to-primitive distances (numpy; numba for spheres).

Conventions: metres, robot base frame, z up; quaternions are (x, y, z, w) as in PyBullet.
A primitive's `size` is (hx, hy, hz) half extents for a box, (r, 0, 0) for a sphere and
(r, half_length, 0) for a cylinder whose axis is its local z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cfplan.core.jit import kernel

BOX, SPHERE, CYLINDER = 0, 1, 2


@dataclass(frozen=True)
class Primitives:
    """P primitives as arrays: kind (P,) int, position (P, 3), quaternion (P, 4), size (P, 3)."""

    kind: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    size: np.ndarray

    def __len__(self) -> int:
        return int(self.kind.shape[0])

    @staticmethod
    def empty() -> Primitives:
        return Primitives(
            np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 4)), np.zeros((0, 3))
        )

    def concat(self, other: Primitives) -> Primitives:
        return Primitives(
            np.concatenate([self.kind, other.kind]),
            np.concatenate([self.position, other.position]),
            np.concatenate([self.quaternion, other.quaternion]),
            np.concatenate([self.size, other.size]),
        )

    def select(self, index: np.ndarray | slice) -> Primitives:
        return Primitives(
            self.kind[index], self.position[index], self.quaternion[index], self.size[index]
        )


def make_primitive(kind: int, position, size, quaternion=(0.0, 0.0, 0.0, 1.0)) -> Primitives:
    """One primitive as a length-1 `Primitives`."""
    return Primitives(
        np.array([kind], np.int64),
        np.asarray(position, float).reshape(1, 3),
        np.asarray(quaternion, float).reshape(1, 4),
        np.asarray(size, float).reshape(1, 3),
    )


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from unit quaternions (..., 4) in (x, y, z, w) order."""
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """The unit quaternion (4,) in (x, y, z, w) order, w >= 0, of a rotation matrix (3, 3)
    (Shepperd's method: from the largest of the four squared components)."""
    R = np.asarray(R, float)
    trace = np.trace(R)
    squares = np.array([1 + 2 * R[0, 0] - trace, 1 + 2 * R[1, 1] - trace,
                        1 + 2 * R[2, 2] - trace, 1 + trace])  # fmt: skip
    k = int(np.argmax(squares))
    q = np.empty(4)
    q[k] = 0.5 * np.sqrt(squares[k])
    f = 0.25 / q[k]
    if k == 3:
        q[:3] = f * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    else:
        i, j = (k + 1) % 3, (k + 2) % 3
        q[3] = f * (R[j, i] - R[i, j])
        q[i] = f * (R[i, k] + R[k, i])
        q[j] = f * (R[j, k] + R[k, j])
    return q if q[3] >= 0 else -q


def random_quaternion(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random unit quaternion (4,), (x, y, z, w)."""
    u1, u2, u3 = rng.random(3)
    return np.array(
        [
            np.sqrt(1 - u1) * np.sin(2 * np.pi * u2),
            np.sqrt(1 - u1) * np.cos(2 * np.pi * u2),
            np.sqrt(u1) * np.sin(2 * np.pi * u3),
            np.sqrt(u1) * np.cos(2 * np.pi * u3),
        ]
    )


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 homogeneous transform to points (N, 3) -> (N, 3)."""
    return points @ T[:3, :3].T + T[:3, 3]


def look_at(eye, target, up) -> np.ndarray:
    """base_T_camera (4, 4) for an optical camera frame (x right, y down, z forward)."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("camera up vector is parallel to the viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def signed_distance(points: np.ndarray, prims: Primitives) -> np.ndarray:
    """Signed distance (N, P) from points (N, 3) to each primitive's surface (< 0 inside)."""
    points = np.atleast_2d(np.asarray(points, float))
    out = np.empty((points.shape[0], len(prims)))
    if len(prims) == 0:
        return out
    R = quat_to_matrix(prims.quaternion)  # (P, 3, 3)
    local = points[:, None, :] - prims.position[None]
    # Only turned primitives need the rotation: for the rest R is exactly the identity and
    # the product would give the same numbers (voxel spheres: 2,000 of them at plan time).
    turned = np.any(R != np.eye(3), axis=(1, 2))
    if np.any(turned):
        local[:, turned] = np.einsum("pji,npj->npi", R[turned], local[:, turned])
    for kind, fn in ((BOX, _sd_box), (SPHERE, _sd_sphere), (CYLINDER, _sd_cylinder)):
        sel = prims.kind == kind
        if np.any(sel):
            out[:, sel] = fn(local[:, sel], prims.size[sel][None])
    return out


def clearance(points: np.ndarray, prims: Primitives) -> np.ndarray:
    """Distance (N,) from each point to the nearest primitive surface (< 0 when inside one)."""
    if len(prims) == 0:
        return np.full(np.atleast_2d(points).shape[0], np.inf)
    if np.all(prims.kind == SPHERE) and not np.any(quat_to_matrix(prims.quaternion) != np.eye(3)):
        # Voxel spheres (plan --depth): no (N, P, 3) arrays, the same numbers.
        points = np.ascontiguousarray(np.atleast_2d(points), float)
        return _sphere_clearance(points, np.ascontiguousarray(prims.position), prims.size[:, 0])
    return signed_distance(points, prims).min(axis=1)


@kernel
def _sphere_clearance(points: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """min over spheres of |point - centre| - radius, (N,), summed in signed_distance's order."""
    out = np.empty(points.shape[0])
    for n in range(points.shape[0]):
        best = np.inf
        for s in range(centres.shape[0]):
            dx = points[n, 0] - centres[s, 0]
            dy = points[n, 1] - centres[s, 1]
            dz = points[n, 2] - centres[s, 2]
            best = min(best, np.sqrt(dx * dx + dy * dy + dz * dz) - radii[s])
        out[n] = best
    return out


def _sd_sphere(p: np.ndarray, size: np.ndarray) -> np.ndarray:
    return np.linalg.norm(p, axis=-1) - size[..., 0]


def _sd_box(p: np.ndarray, size: np.ndarray) -> np.ndarray:
    q = np.abs(p) - size
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(q.max(axis=-1), 0.0)
    return outside + inside


def _sd_cylinder(p: np.ndarray, size: np.ndarray) -> np.ndarray:
    radial = np.linalg.norm(p[..., :2], axis=-1) - size[..., 0]
    axial = np.abs(p[..., 2]) - size[..., 1]
    q = np.stack([radial, axial], -1)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(q.max(axis=-1), 0.0)
    return outside + inside
