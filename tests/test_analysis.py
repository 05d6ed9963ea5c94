"""The Analysis result object: query input handling, collision semantics and the JSON vocabulary."""

from __future__ import annotations

import math

import numpy as np
import pytest

import solver
from solver import InvalidConfigurationError

U_SHAPE = [[0, 0], [3, 0], [3, 2], [2, 2], [2, 0.5], [1, 0.5], [1, 2], [0, 2]]
VOCABULARY = [
    "separation",
    "in_collision",
    "d_plus",
    "squeeze_caged",
    "maximal_cage_id",
    "d_minus",
    "stretch_caged",
    "minimal_cage_id",
    "trapped",
]


@pytest.fixture(scope="module")
def u_shape() -> solver.Analysis:
    return solver.analyze([U_SHAPE], minimal=False)


def test_query_shapes_agree(u_shape: solver.Analysis) -> None:
    C = np.array([[[-1, 1], [4, 1]], [[1.5, 1], [1.5, 3]]], dtype=float)
    a = u_shape.query(C)
    b = u_shape.query(C[:, 0], C[:, 1])
    np.testing.assert_array_equal(a.d_plus, b.d_plus)
    np.testing.assert_allclose(a.separation, [5.0, 2.0])
    assert len(a) == 2


@pytest.mark.parametrize(
    "configs",
    [[[[0, 0], [1, 1]], [[0, math.nan], [1, 1]]], [[[0, 0], [1, 1]], [[0, 0], [1, math.inf]]]],
)
def test_non_finite_configuration_names_its_index(u_shape: solver.Analysis, configs) -> None:
    with pytest.raises(InvalidConfigurationError) as info:
        u_shape.query(configs)
    assert info.value.index == 1


def test_malformed_configurations(u_shape: solver.Analysis) -> None:
    with pytest.raises(InvalidConfigurationError):
        u_shape.query([[0, 0], [1, 1]])
    with pytest.raises(InvalidConfigurationError):
        u_shape.query([[[0, 0], ["a", 1]]])
    with pytest.raises(InvalidConfigurationError):
        u_shape.query(np.zeros((3, 2)), np.zeros((4, 2)))


def test_collision_and_boundary(u_shape: solver.Analysis) -> None:
    C = np.array(
        [
            [[0.5, 1.0], [5, 5]],  # finger strictly inside the left arm
            [[0.0, 1.0], [5, 5]],  # finger on the boundary: allowed
            [[1.5, 0.5], [1.5, 3.0]],  # on the pocket's floor and above the mouth
        ]
    )
    q = u_shape.query(C)
    assert q.in_collision.tolist() == [True, False, False]
    assert math.isnan(q.d_plus[0]) and not q.squeeze_caged[0] and q.maximal_cage_id[0] == -1
    assert q.d_plus[1] == pytest.approx(q.separation[1])
    rec = q.to_records()
    assert list(rec[0]) == VOCABULARY
    assert rec[0]["d_plus"] is None and rec[0]["maximal_cage_id"] is None and rec[0]["in_collision"] is True
    assert rec[1]["d_minus"] is None  # minimal cages were not analysed


def test_u_shape_pocket_is_not_a_squeeze_cage(u_shape: solver.Analysis) -> None:
    """A pocket open to the top: a finger inside and one outside can always meet by the mouth."""
    C = np.array([[[1.5, 1.0], [-1.0, 1.0]], [[1.5, 1.0], [4.0, 1.0]]])
    q = u_shape.query(C)
    assert not q.squeeze_caged.any()


def test_counts_and_cage_records(u_shape: solver.Analysis) -> None:
    assert u_shape.counts == {"maximal_cages": len(u_shape.maximal_cages), "minimal_cages": 0}
    for c in u_shape.maximal_cages:
        d = c.to_dict()
        assert set(d) == {"cage_id", "d_plus", "margin", "grasp", "pieces"}
        assert set(d["grasp"]) == {"u", "v", "separation"}
        assert d["d_plus"] > d["grasp"]["separation"]
        assert d["margin"] == d["d_plus"] - d["grasp"]["separation"]
        assert math.dist(d["grasp"]["u"], d["grasp"]["v"]) == pytest.approx(d["grasp"]["separation"])


def test_unknown_method() -> None:
    with pytest.raises(ValueError, match="method"):
        solver.analyze([U_SHAPE], method="magic")
