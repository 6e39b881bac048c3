"""The package-wide cache stamp: any kernel source change invalidates every cached kernel."""

import shutil

from cfplan.core import jit
from cfplan.robot import kinematics


def test_the_stamp_changes_with_any_kernel_source_and_only_with_those(tmp_path):
    root = tmp_path / "pkg"
    shutil.copytree(jit.PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__", "assets"))
    before = jit.package_stamp(root)
    (root / "api.py").write_text((root / "api.py").read_text() + "\n# no kernel here\n")
    assert jit.package_stamp.__wrapped__(root) == before  # a module without kernels
    grid = root / "core" / "grid.py"
    grid.write_text(grid.read_text().replace("min(int(", "min( int(", 1))
    assert jit.package_stamp.__wrapped__(root) != before  # a callee of other files' kernels


def test_every_kernel_is_cached_under_the_package_stamp():
    kinematics.ee_position([0.0] * 7)  # compiles or loads body_frames and ee_point
    for dispatcher in (kinematics.body_frames, kinematics.ee_point):
        locator = dispatcher._cache._impl.locator
        assert isinstance(
            locator, jit.InTreeLocator | jit.UserWideLocator | jit.UserProvidedLocator
        )
        assert locator.get_source_stamp() == jit.package_stamp()
