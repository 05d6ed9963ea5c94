"""The shared oracle cases (tests/data/oracle): d⁺ exact, d⁻ within tolerance, verdicts outside the band."""

from __future__ import annotations

import functools

import pytest
from oracle import case_names, check_result, load_case

import solver


@functools.cache
def _result(name: str, method: str):
    case = load_case(name)
    res = solver.analyze(case.polygons, method=method)
    return res.query(case.configurations)


@pytest.mark.parametrize("method", ["convex", "edges"])
@pytest.mark.parametrize("name", case_names())
def test_oracle_case(name: str, method: str) -> None:
    failures = check_result(load_case(name), _result(name, method), plus=True, minus=True)
    assert not failures, f"{name}/{method}: {len(failures)} failures, e.g. " + "; ".join(failures[:5])
