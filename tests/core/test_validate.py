"""The edge checks every command and the Python API share."""

import numpy as np
import pytest

from cfplan.core.validate import (
    finite_vector,
    joint_configuration,
    positive_integer,
    positive_number,
    rigid_transform,
)
from cfplan.errors import CfplanError
from cfplan.robot.panda import Q_LOWER, Q_UPPER


def test_finite_vector_counts_and_finiteness():
    np.testing.assert_array_equal(finite_vector([1, 2, 3], 3, "--goal"), [1.0, 2.0, 3.0])
    with pytest.raises(CfplanError, match="--goal must be 3 numbers, got 2"):
        finite_vector([1, 2], 3, "--goal")
    with pytest.raises(CfplanError, match="finite"):
        finite_vector([1, np.nan, 3], 3, "--goal")
    with pytest.raises(CfplanError, match="3 numbers"):
        finite_vector(["a", "b", "c"], 3, "--goal")


def test_rigid_transform():
    T = np.eye(4)
    T[:3, 3] = [1, 2, 3]
    assert rigid_transform(T, "T") is not None
    scaled = T.copy()
    scaled[:3, :3] *= 2
    reflected = T.copy()
    reflected[:3, 0] *= -1
    bottom = T.copy()
    bottom[3, 2] = 1
    for bad, phrase in ((scaled, "orthonormal"), (reflected, "reflection"), (bottom, "last row")):
        with pytest.raises(CfplanError, match=phrase):
            rigid_transform(bad, "T")
    with pytest.raises(CfplanError, match="4x4"):
        rigid_transform(np.eye(3), "T")


def test_numbers_and_joints():
    assert positive_integer(640, "width") == 640
    assert positive_integer(640.0, "width") == 640
    for bad in (0, -1, 640.7, True, "640"):
        with pytest.raises(CfplanError, match="positive integer"):
            positive_integer(bad, "width")
    assert positive_number("0.001", "scale") == 0.001
    for bad in (0, -1, float("inf"), "x"):
        with pytest.raises(CfplanError):
            positive_number(bad, "scale")
    mid = (Q_LOWER + Q_UPPER) / 2
    np.testing.assert_array_equal(joint_configuration(mid, Q_LOWER, Q_UPPER), mid)
    over = mid.copy()
    over[3] = Q_UPPER[3] + 0.1
    with pytest.raises(CfplanError, match="joint 4"):
        joint_configuration(over, Q_LOWER, Q_UPPER)
