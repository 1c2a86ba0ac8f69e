"""Pairing a sweep's episodes by scenario (geometry, pose index, seed), shared by the report's
paired comparisons and its claims check (:mod:`.claims`)."""

from __future__ import annotations

from collections import defaultdict

__all__ = ["by_scenario", "paired_values"]


def by_scenario(data: dict) -> dict[str, dict[tuple, dict]]:
    """method -> {(geometry, pose_index, seed): summary} of the successful episodes."""
    out: dict[str, dict[tuple, dict]] = defaultdict(dict)
    for r in data["ok"]:
        out[r["method"]][(r["geometry"], r.get("pose_index"), r.get("seed"))] = r["summary"]
    return out


def paired_values(scen: dict, a: str, b: str, key: str, scale: float,
                  geometry: str | None = None) -> tuple[list, list, list]:
    """Values of ``key`` × ``scale`` of methods ``a`` and ``b`` on the scenarios both ran (on
    ``geometry``, else all), in scenario order, and each scenario's geometry."""
    sa, sb = scen.get(a, {}), scen.get(b, {})
    keys = sorted((k for k in sa if k in sb and (geometry is None or k[0] == geometry)),
                  key=lambda k: tuple(map(str, k)))
    va, vb = [], []
    for k in keys:
        x, y = sa[k].get(key), sb[k].get(key)
        va.append(None if x is None else x * scale)
        vb.append(None if y is None else y * scale)
    return va, vb, [k[0] for k in keys]
