"""Does the contact screen miss a contact? Reads an evaluate results.h5 and counts the
method paths whose arm clearance (PyBullet's closest points between every link mesh and
every obstacle at each waypoint, no screen) is <= 0, and how many of those the screened
dense re-check did not call contact (it should be none).

    python scripts/studies/check_screen.py runs/R/results.h5
"""

from __future__ import annotations

import argparse

import h5py


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("results")
    args = parser.parse_args()
    total = touching = missed = 0
    with h5py.File(args.results, "r") as f:
        for scene in f:
            for method in f[scene]:
                g = f[scene][method]
                total += 1
                if bool(g["refused"][()]) or float(g["arm_clearance"][()]) > 0.0:
                    continue
                touching += 1
                if not bool(g["contact"][()]):
                    missed += 1
                    print(f"missed: {scene} {method} arm clearance {g['arm_clearance'][()]:.4f}")
    print(
        f"{total} method paths; arm clearance <= 0 on {touching}; "
        f"not called contact by the screened check: {missed}"
    )


if __name__ == "__main__":
    main()
