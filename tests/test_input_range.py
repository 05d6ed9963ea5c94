"""The stated input range of the library (solver.geometry): outside it a typed error names the cause and where;
inside, scaled objects give the scaled answers (issue 9)."""

from __future__ import annotations

import numpy as np
import pytest
from shapes import scale, u_shape

import solver
from solver.geometry import COORDINATE_LIMIT, FINGER_RADIUS_MAX_REL, SIZE_MIN


@pytest.mark.parametrize(
    ("factor", "radius", "cause"),
    [
        (1e100, 0.0, "overflow"),
        (1e155, 0.0, "overflow"),  # squares overflowed: "zero area (all vertices are collinear)"
        (1e-100, 0.0, "underflow"),
        (1.0, 1e308, "overflow"),
        (1.0, 10 * FINGER_RADIUS_MAX_REL, "radius_too_large"),
    ],
)
def test_outside_the_range(factor: float, radius: float, cause: str) -> None:
    with pytest.raises(solver.OutOfRangeError) as info:
        solver.make_object(scale(u_shape(), factor), radius)
    assert info.value.cause == cause
    assert info.value.to_dict()["cause"] == cause
    assert isinstance(info.value, solver.InvalidObjectError)


def test_features_name_the_vertex() -> None:
    square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    notch = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1 - 1e-10, 1 + 1e-10], [0.0, 1.0]]
    with pytest.raises(solver.OutOfRangeError, match="edge starting at vertex 2") as info:
        solver.make_object([[[x + 3, y] for x, y in square], [[x + 6, y] for x, y in square], notch])
    assert (info.value.cause, info.value.polygon, info.value.vertex) == ("feature_too_small", 2, 2)
    near = [[1 + 1e-10, 0.0], [2.0, 0.0], [2.0, 1.0], [1 + 1e-10, 1.0]]
    with pytest.raises(solver.OutOfRangeError, match="apart") as info:
        solver.make_object([square, near])
    assert info.value.cause == "feature_too_small"
    # the same gap is fine relative to the size at the origin, but not at 1e9 (coordinate precision)
    solver.make_object([[[x * 1e-3, y * 1e-3] for x, y in square]])
    with pytest.raises(solver.OutOfRangeError, match="nearer to the origin"):
        solver.make_object([[[x * 1e-7 + 1e9, y * 1e-7 + 1e9] for x, y in square]])


def test_the_bounds_themselves() -> None:
    """Just inside the range a scaled U gives the scaled answers (the exact predicates do not overflow)."""
    C = np.array([[[0.9, 0.6], [0.9, -0.3]], [[0.2, 1.7], [1.6, 1.7]], [[0.9, 1.0], [2.5, 0.5]]])
    base = solver.analyze(u_shape()).query(C)
    for f in (1e3 * SIZE_MIN, 1e-3 * COORDINATE_LIMIT):
        q = solver.analyze(scale(u_shape(), f)).query(C * f)
        np.testing.assert_allclose(q.d_plus / f, base.d_plus, rtol=1e-9)
        np.testing.assert_allclose(q.d_minus / f, base.d_minus, rtol=1e-9)


def test_fingers_outside_the_range() -> None:
    a = solver.analyze(u_shape())
    with pytest.raises(solver.InvalidConfigurationError, match="input range") as info:
        a.query([[[3.0, 3.0], [4.0, 4.0]], [[1e308, 0.0], [0.0, -1e308]]])
    assert info.value.index == 1
    path = np.array([[[3.0, 3.0], [4.0, 4.0]], [[3.0, 3.0], [4.0, 1e61]]])
    with pytest.raises(solver.InvalidConfigurationError, match="input range") as info:
        a.check_paths([path, path[:1].repeat(2, axis=0)])
    assert (info.value.path, info.value.waypoint) == (0, 1)
    with pytest.raises(solver.InvalidConfigurationError, match="input range"):
        a.plan_path([[3.0, 3.0], [4.0, 4.0]], [[3.0, 3.0], [4.0, -1e61]])


def test_argument_errors_are_solver_errors() -> None:
    with pytest.raises(solver.CagingError):
        solver.analyze(u_shape(), method="nope")
    with pytest.raises(solver.CagingError):
        solver.analyze(u_shape()).plan_path([[3.0, 3.0], [4.0, 4.0]], [[3.0, 3.0], [5.0, 5.0]], problem="nope")
