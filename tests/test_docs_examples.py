"""The README's library example runs and shows what its comments say: a cage of each kind and its numbers."""

from __future__ import annotations

import re

import numpy as np
from _service_server import REPO


def _library_example() -> str:
    readme = (REPO / "README.md").read_text()
    section = readme[readme.index("## The library") :]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match is not None
    return match.group(1)


def test_the_readme_library_example_shows_cages_and_their_numbers() -> None:
    scope: dict[str, object] = {}
    exec(compile(_library_example(), "README.md", "exec"), scope)  # noqa: S102 - our own documentation
    res, q = scope["res"], scope["q"]
    assert [round(c.d_plus, 4) for c in res.maximal_cages] == [0.4243, 0.4243]  # type: ignore[attr-defined]
    assert [round(c.d_minus, 4) for c in res.minimal_cages] == [1.9105]  # type: ignore[attr-defined]
    np.testing.assert_allclose(q.separation, [0.34, 2.1633, 1.6], atol=1e-4)  # type: ignore[attr-defined]
    np.testing.assert_allclose(q.d_plus, [0.4243, 2.1633, 1.6], atol=1e-4)  # type: ignore[attr-defined]
    np.testing.assert_allclose(q.d_minus, [0.34, 1.9105, 1.6], atol=1e-4)  # type: ignore[attr-defined]
    assert q.squeeze_caged.tolist() == [True, False, False]  # type: ignore[attr-defined]
    assert q.stretch_caged.tolist() == [False, True, False]  # type: ignore[attr-defined]
    assert q.maximal_cage_id.tolist() == [0, -1, -1] and q.minimal_cage_id.tolist() == [-1, 0, -1]  # type: ignore[attr-defined]
    r, plan, other = scope["r"], scope["plan"], scope["other"]
    assert r.collision_free.tolist() == [True] and r.squeeze.caged_throughout.tolist() == [False]  # type: ignore[attr-defined]
    assert r.squeeze.violation_segment.tolist() == [1] and round(r.squeeze.violation_t[0], 4) == 0.2586  # type: ignore[attr-defined]
    assert plan.found and round(plan.margin, 4) == 0.0537  # type: ignore[attr-defined]
    assert other.found and round(other.margin, 4) == 0.0895  # type: ignore[attr-defined]
