"""Fit the Panda's conservative sphere model from the URDF's collision meshes.

Reads franka_panda/panda.urdf and its collision meshes from pybullet_data, samples every
mesh surface (vertices plus points on every triangle, <= 4 mm apart), and covers each body
(links 0-7, and the hand with both fingers open at 0.04 m) with a few spheres: a minimax
k-means (assign each sample to its nearest centre, move each centre to the centre of the
smallest ball round its samples, repeat); every sample lies inside the sphere it is
assigned to, so the model is conservative by construction. Rounded values are rounded
outward (radius up by the centre's rounding error), then the script checks coverage again
and prints the table's figures: sphere count, per body, and the worst over-coverage (how
far the union's outer surface stands off the mesh).

    python scripts/tools/fit_spheres.py            # writes cfplan/robot/sphere_table.py
    python scripts/tools/fit_spheres.py --check    # only prints the figures of the current table
    python scripts/tools/fit_spheres.py --fine [--check]   # the final check's model, FINE_FACTOR x

The planner and controller use the coarse table (every kernel's cost grows with the sphere
count); the final whole-arm check of a path uses the fine one, which stands off the meshes
by less, so that goals near a surface are not refused for the coarse model's bulk.
"""

from __future__ import annotations

import argparse
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet_data
from scipy.spatial import cKDTree

from cfplan.robot.panda import origin_transform

ROOT = Path(__file__).resolve().parents[2]
TABLE = ROOT / "cfplan" / "robot" / "sphere_table.py"
FINE_TABLE = ROOT / "cfplan" / "robot" / "sphere_table_fine.py"
FINE_FACTOR = 4  # spheres per body of the fine model, as a multiple of COUNTS
FINE_NOTE = "The final whole-arm check's second model (robot.distance.check_path).\n"
URDF = Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"
# Spheres per body: more where a body is long or oddly shaped (total 57).
COUNTS = {
    "panda_link0": 5,
    "panda_link1": 6,
    "panda_link2": 6,
    "panda_link3": 6,
    "panda_link4": 6,
    "panda_link5": 8,
    "panda_link6": 6,
    "panda_link7": 4,
    "panda_hand": 10,
}
FINGER_OPENING = 0.04  # m, what the simulator holds the fingers at
SAMPLE_SPACING = 0.004  # m between surface samples
DECIMALS = 4


def origin_of(element) -> np.ndarray:
    """The transform of an element's <origin> (identity without one)."""
    origin = element.find("origin") if element is not None else None
    if origin is None:
        return np.eye(4)
    xyz = origin.get("xyz", "0 0 0").split()
    rpy = origin.get("rpy", "0 0 0").split()
    return origin_transform(xyz, rpy)


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangles (F, 3) of a Wavefront OBJ (polygons fanned)."""
    verts, faces = [], []
    for line in path.read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            verts.append([float(v) for v in parts[1:4]])
        elif parts[0] == "f":
            idx = [int(p.split("/")[0]) - 1 for p in parts[1:]]
            faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
    return np.array(verts), np.array(faces, np.int64)


def surface_samples(verts: np.ndarray, faces: np.ndarray, spacing: float) -> np.ndarray:
    """The vertices and a barycentric grid of points on every triangle, <= spacing apart."""
    points = [verts]
    for a, b, c in verts[faces]:
        n = int(
            math.ceil(
                max(np.linalg.norm(b - a), np.linalg.norm(c - a), np.linalg.norm(c - b)) / spacing
            )
        )
        if n < 2:
            continue
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        u, v = i[keep] / n, j[keep] / n
        points.append(a + u[:, None] * (b - a) + v[:, None] * (c - a))
    return np.vstack(points)


def collision_geometry(root) -> dict[str, np.ndarray]:
    """Surface samples (P, 3) of each body in its own frame (fingers in the hand frame)."""
    mesh_dir = URDF.parent
    links = {link.get("name"): link for link in root.findall("link")}
    joints = {j.find("child").get("link"): j for j in root.findall("joint")}

    def samples(name: str) -> np.ndarray:
        collision = links[name].find("collision")
        filename = collision.find("geometry/mesh").get("filename").replace("package://", "")
        verts, faces = read_obj(mesh_dir / filename)
        pts = surface_samples(verts, faces, SAMPLE_SPACING)
        T = origin_of(collision)
        return pts @ T[:3, :3].T + T[:3, 3]

    bodies = {name: samples(name) for name in COUNTS}
    for finger, side in (("panda_leftfinger", 1.0), ("panda_rightfinger", -1.0)):
        T = origin_of(joints[finger])  # hand -> finger at zero opening
        T[:3, 3] += side * FINGER_OPENING * np.array([0.0, 1.0, 0.0])
        pts = samples(finger)
        bodies["panda_hand"] = np.vstack([bodies["panda_hand"], pts @ T[:3, :3].T + T[:3, 3]])
    return bodies


def enclosing_centre(points: np.ndarray, iterations: int = 300) -> np.ndarray:
    """Approximate centre of the smallest ball round points (Badoiu-Clarkson)."""
    c = points.mean(axis=0)
    for i in range(1, iterations + 1):
        far = points[np.argmax(np.sum((points - c) ** 2, axis=1))]
        c = c + (far - c) / (i + 1)
    return c


def fit_body(points: np.ndarray, k: int, rounds: int = 40) -> np.ndarray:
    """k spheres (k, 4) covering points: minimax k-means from a farthest-point start."""
    centres = [points[np.argmin(points[:, 2])]]
    for _ in range(1, k):
        d = np.min(np.linalg.norm(points[:, None] - np.array(centres)[None], axis=2), axis=1)
        centres.append(points[np.argmax(d)])
    centres = np.array(centres)
    radii = np.zeros(k)
    for _ in range(rounds):
        # Assign by the growth each sphere would need: balances the radii.
        dist = np.linalg.norm(points[:, None] - centres[None], axis=2)
        owner = np.argmin(np.maximum(dist - radii[None], 0.0) + 1e-3 * dist, axis=1)
        for s in range(k):
            mine = points[owner == s]
            if len(mine):
                centres[s] = enclosing_centre(mine)
                radii[s] = np.linalg.norm(mine - centres[s], axis=1).max()
    dist = np.linalg.norm(points[:, None] - centres[None], axis=2)
    owner = np.argmin(dist - radii[None], axis=1)
    for s in range(k):
        mine = points[owner == s]
        radii[s] = np.linalg.norm(mine - centres[s], axis=1).max() if len(mine) else 0.0
    keep = radii > 0
    return np.column_stack([centres[keep], radii[keep]])


def outward_rounded(spheres: np.ndarray) -> np.ndarray:
    """Centres rounded to DECIMALS; radii grown by the centre's rounding error, rounded up."""
    step = 10.0**-DECIMALS
    centres = np.round(spheres[:, :3], DECIMALS)
    moved = np.linalg.norm(centres - spheres[:, :3], axis=1)
    radii = np.ceil((spheres[:, 3] + moved) / step - 1e-9) * step
    return np.column_stack([centres, radii])


def coverage_figures(bodies: dict[str, np.ndarray], table: dict[str, np.ndarray]) -> dict:
    """Worst uncovered sample (<= 0 means every sample inside) and the worst over-coverage:
    the largest distance from a point of the union's outer surface to the mesh samples;
    per body, its median, 95th percentile and maximum over random points of that surface."""
    worst_outside, worst_over = -np.inf, 0.0
    per_body = {}
    rng = np.random.default_rng(0)
    for name, pts in bodies.items():
        over = []
        sph = table[name]
        inside = np.min(
            np.linalg.norm(pts[:, None] - sph[None, :, :3], axis=2) - sph[None, :, 3], axis=1
        )
        worst_outside = max(worst_outside, float(inside.max()))
        tree = cKDTree(pts)
        for c in sph:
            dirs = rng.normal(size=(400, 3))
            surf = c[:3] + c[3] * dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
            gap = np.linalg.norm(surf[:, None] - sph[None, :, :3], axis=2) - sph[None, :, 3]
            outer = surf[np.all(gap >= -1e-9, axis=1)]  # on no other sphere's inside
            if len(outer):
                over.append(tree.query(outer)[0])
        over = np.concatenate(over)
        worst_over = max(worst_over, float(over.max()))
        per_body[name] = np.percentile(over, [50, 95, 100])
    return {
        "worst_outside_m": worst_outside,
        "worst_over_coverage_m": worst_over,
        "over_coverage_m": per_body,
    }


def write_table(table: dict[str, np.ndarray], figures: dict, path: Path, what: str) -> None:
    rows = []
    for body, sph in table.items():
        index = list(COUNTS).index(body)
        for x, y, z, r in sph:
            rows.append(f"        ({index}, {x:.4f}, {y:.4f}, {z:.4f}, {r:.4f}),  # {body}")
    text = (
        '"""The Panda sphere model: (body, x, y, z, radius) in each body\'s frame, metres.\n\n'
        f"{what}"
        "Generated by scripts/tools/fit_spheres.py from the collision meshes of pybullet_data's\n"
        "franka_panda/panda.urdf (fingers open at 0.04 m, in the hand frame); do not edit.\n"
        f"{sum(len(s) for s in table.values())} spheres; every mesh surface sample lies inside; "
        f"worst over-coverage {figures['worst_over_coverage_m'] * 100:.1f} cm.\n"
        '"""\n\nimport numpy as np\n\n'
        f"BODIES = {tuple(COUNTS)!r}\n"
        "SPHERES = np.array(\n    [\n" + "\n".join(rows) + "\n    ]\n)\n"
    )
    path.write_text(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="print the current table's figures")
    parser.add_argument("--fine", action="store_true", help="the final check's model")
    args = parser.parse_args()
    bodies = collision_geometry(ET.parse(URDF).getroot())
    factor, path = (FINE_FACTOR, FINE_TABLE) if args.fine else (1, TABLE)
    if args.check:
        if args.fine:
            from cfplan.robot.sphere_table_fine import BODIES, SPHERES
        else:
            from cfplan.robot.sphere_table import BODIES, SPHERES

        table = {name: SPHERES[SPHERES[:, 0] == i, 1:] for i, name in enumerate(BODIES)}
    else:
        table = {
            name: outward_rounded(fit_body(bodies[name], k * factor)) for name, k in COUNTS.items()
        }
    figures = coverage_figures(bodies, table)
    print(
        "| body | spheres | largest radius [cm] | surface samples | over-coverage p50 / p95 "
        "/ max [cm] |"
    )
    print("| --- | --- | --- | --- | --- |")
    for name, sph in table.items():
        over = " / ".join(f"{v * 100:.1f}" for v in figures["over_coverage_m"][name])
        print(
            f"| {name} | {len(sph)} | {sph[:, 3].max() * 100:.1f} | {len(bodies[name])} | {over} |"
        )
    total = sum(len(s) for s in table.values())
    outside_mm = figures["worst_outside_m"] * 1000
    over_cm = figures["worst_over_coverage_m"] * 100
    print(f"\n{total} spheres; worst sample outside its sphere {outside_mm:.3f} mm (<= 0: all")
    print(f"inside); worst over-coverage {over_cm:.2f} cm")
    if not args.check:
        write_table(table, figures, path, FINE_NOTE if args.fine else "")
        print(f"wrote {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
