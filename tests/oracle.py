"""Reference cases (``tests/data/oracle/*.json``) and the rule that checks a solver's answers against them.

Each case holds an object, ~200 configurations and grid answers on a fine (R = 90) and a coarse (R = 67)
grid, plus ``d_plus_exact`` from an exact convex-cell computation (format: ``tests/data/oracle/README.md``).
A value agrees with the reference when ``|value − reference| <= max(2.5 h_fine, 2 |reference − coarse|)``;
a cage verdict is only judged where the reference's cage margin exceeds that tolerance.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ORACLE_DIR", "OracleCase", "case_names", "load_case", "tolerance", "check_result"]

ORACLE_DIR = Path(__file__).resolve().parent / "data" / "oracle"


@dataclass(frozen=True)
class OracleCase:
    """One reference object with its configurations and answers (NaN where the file has null)."""

    name: str
    polygons: list[list[list[float]]]
    configurations: np.ndarray  # (M, 2, 2)
    kinds: list[str]
    valid: np.ndarray  # bool: neither finger strictly inside the object
    separation: np.ndarray
    segment_free: np.ndarray  # bool
    rays_free: np.ndarray  # bool
    d_plus: np.ndarray  # fine-grid reference
    d_minus: np.ndarray
    d_plus_coarse: np.ndarray
    d_minus_coarse: np.ndarray
    d_plus_exact: np.ndarray  # exact d⁺ (convex cells); NaN for invalid configurations
    h_fine: float
    h_coarse: float
    D: float  # diagonal of the object's bounding box
    tol_plus: np.ndarray
    tol_minus: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    grids: dict[str, dict[str, Any]] = field(default_factory=dict)  # "fine" / "coarse" grid parameters

    def __len__(self) -> int:
        return len(self.configurations)


def case_names() -> list[str]:
    """Names of the stored reference cases, sorted."""
    return sorted(p.stem for p in ORACLE_DIR.glob("*.json") if not p.stem.startswith("_"))


def _column(results: list[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([np.nan if r.get(key) is None else r[key] for r in results], dtype=float)


def tolerance(reference: np.ndarray, coarse: np.ndarray, h_fine: float) -> np.ndarray:
    """max(2.5 h_fine, 2 |reference − coarse|) per configuration (2.5 h_fine where either is missing)."""
    with np.errstate(invalid="ignore"):
        spread = np.nan_to_num(2.0 * np.abs(np.asarray(reference, float) - np.asarray(coarse, float)), nan=0.0)
    return np.maximum(2.5 * h_fine, spread)


@cache
def load_case(name: str) -> OracleCase:
    """Load ``tests/data/oracle/<name>.json`` (cached; treat the arrays as read-only)."""
    raw = json.loads((ORACLE_DIR / f"{name}.json").read_text())
    fine, coarse = raw["answers"]["results"], raw["answers_coarse"]["results"]
    h_fine, h_coarse = float(raw["answers"]["grid"]["h"]), float(raw["answers_coarse"]["grid"]["h"])
    d_plus, d_minus = _column(fine, "d_plus"), _column(fine, "d_minus")
    d_plus_c, d_minus_c = _column(coarse, "d_plus"), _column(coarse, "d_minus")
    arrays = dict(
        configurations=np.asarray(raw["configurations"], dtype=float),
        valid=np.array([bool(r["valid"]) for r in fine]),
        separation=_column(fine, "w"),
        segment_free=np.array([bool(r.get("segment_free")) for r in fine]),
        rays_free=np.array([bool(r.get("rays_free")) for r in fine]),
        d_plus=d_plus, d_minus=d_minus, d_plus_coarse=d_plus_c, d_minus_coarse=d_minus_c,
        d_plus_exact=_column(fine, "d_plus_exact"),
        tol_plus=tolerance(d_plus, d_plus_c, h_fine), tol_minus=tolerance(d_minus, d_minus_c, h_fine),
    )
    for a in arrays.values():
        a.setflags(write=False)
    return OracleCase(
        name=raw["name"], polygons=raw["object"]["polygons"], kinds=list(raw["kinds"]),
        h_fine=h_fine, h_coarse=h_coarse, D=float(raw["answers"]["grid"]["D"]), meta=dict(raw.get("meta", {})),
        grids={"fine": raw["answers"]["grid"], "coarse": raw["answers_coarse"]["grid"]}, **arrays,
    )


def _get(result: Any, name: str) -> np.ndarray | None:
    """A field of a QueryResult-like object (attribute or mapping key), as an array, or None if absent."""
    value = result.get(name) if isinstance(result, Mapping) else getattr(result, name, None)
    return None if value is None else np.asarray(value)


def check_result(
    case: OracleCase,
    result: Any,
    *,
    plus: bool = True,
    minus: bool = True,
    rel: float = 1e-9,
) -> list[str]:
    """Human-readable disagreements between a solver's answers and a reference case (empty: all agree).

    ``result`` has arrays ``d_plus, d_minus, squeeze_caged, stretch_caged, in_collision`` (and optionally
    ``separation``), one entry per configuration of the case, like ``solver.QueryResult``. Checked:
    invalid configurations are ``in_collision`` with NaN values and valid ones are not; each value lies
    within the tolerance of the fine reference; d⁺ equals ``d_plus_exact`` to ``rel`` relative; a cage
    verdict agrees with the reference wherever the reference's margin (d⁺ − w, w − d⁻) exceeds the
    tolerance, and with ``d_plus_exact`` wherever that is clearly above or equal to w; ``squeeze_caged`` ⇔
    w < d⁺ and ``stretch_caged`` ⇔ w > d⁻ for the solver's own values.
    """
    fails: list[str] = []
    M = len(case)
    w = case.separation
    floor = 1e-12 * case.D

    def label(i: int) -> str:
        u, v = case.configurations[i]
        where = f"u=({u[0]:.4g}, {u[1]:.4g}), v=({v[0]:.4g}, {v[1]:.4g}), w={w[i]:.6g}"
        return f"{case.name}[{i}] ({case.kinds[i]}, {where})"

    coll = _get(result, "in_collision")
    if coll is None or len(coll) != M:
        return [f"{case.name}: result must carry in_collision for all {M} configurations"]
    coll = coll.astype(bool)
    for i in np.nonzero(coll != ~case.valid)[0]:
        fails.append(f"{label(i)}: in_collision={bool(coll[i])}, reference valid={bool(case.valid[i])}")
    sep = _get(result, "separation")
    if sep is not None:
        for i in np.nonzero(np.abs(sep.astype(float) - w) > rel * np.maximum(w, 1.0))[0]:
            fails.append(f"{label(i)}: separation {float(sep[i]):.12g} != {w[i]:.12g}")

    specs = []
    if plus:
        specs.append(("d_plus", "squeeze_caged", case.d_plus, case.tol_plus, +1.0))
    if minus:
        specs.append(("d_minus", "stretch_caged", case.d_minus, case.tol_minus, -1.0))
    for vname, cname, ref, tol, sign in specs:
        value = _get(result, vname)
        caged = _get(result, cname)
        if value is None or caged is None or len(value) != M or len(caged) != M:
            fails.append(f"{case.name}: result must carry {vname} and {cname} for all {M} configurations")
            continue
        value = value.astype(float)
        caged = caged.astype(bool)
        for i in range(M):
            if not case.valid[i]:
                if not math.isnan(value[i]):
                    fails.append(f"{label(i)}: {vname}={value[i]:.6g} for a configuration in collision (want NaN)")
                continue
            x = value[i]
            if math.isnan(x):
                fails.append(f"{label(i)}: {vname} is NaN for a valid configuration")
                continue
            if not math.isnan(ref[i]) and not abs(x - ref[i]) <= tol[i]:
                fails.append(f"{label(i)}: {vname}={x:.6g}, reference {ref[i]:.6g} ± {tol[i]:.3g} "
                             f"(off by {(x - ref[i]) / case.h_fine:+.2f} h)")
            own_margin = sign * (x - w[i])
            if (own_margin <= 0.0) if caged[i] else (abs(own_margin) > rel * max(w[i], 1.0)):
                fails.append(f"{label(i)}: {cname}={bool(caged[i])} but {vname} − w = {x - w[i]:.3g} "
                             f"(contract: caged ⇔ {'w < d⁺' if sign > 0 else 'w > d⁻'}, else equal to w)")
            if not math.isnan(ref[i]):
                ref_margin = sign * (ref[i] - w[i])
                if ref_margin > tol[i] and not caged[i]:
                    fails.append(f"{label(i)}: {cname}=False, but the reference {vname}={ref[i]:.6g} is caged "
                                 f"by a margin {ref_margin:.3g} > tolerance {tol[i]:.3g}")
                if ref_margin <= 0.0 and caged[i] and own_margin > tol[i]:
                    fails.append(f"{label(i)}: {cname}=True by a margin {own_margin:.3g}, but the reference "
                                 f"{vname}={ref[i]:.6g} is not caged")
            if vname == "d_plus" and not math.isnan(case.d_plus_exact[i]):
                ex = case.d_plus_exact[i]
                if not abs(x - ex) <= rel * abs(ex) + floor:
                    fails.append(f"{label(i)}: d_plus={x:.12g}, exact {ex:.12g} (relative {abs(x - ex) / ex:.2e})")
                ex_margin = ex - w[i]
                if ex_margin > rel * max(w[i], 1.0) and not caged[i]:
                    fails.append(f"{label(i)}: squeeze_caged=False, but exact d_plus={ex:.12g} > w")
                if abs(ex_margin) <= floor and caged[i]:
                    fails.append(f"{label(i)}: squeeze_caged=True, but exact d_plus = w")
    return fails
