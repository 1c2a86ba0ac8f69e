"""The BayesContact paper's simulation claims (Sec. VI, Table I, Figs. 5-6, the abstract) checked
against a sweep: each claim, the paper's figure, the sweep's value with its 95 % interval and a
verdict.

Verdicts: ``supported`` (the interval lies on the claimed side of no effect), ``contradicted``
(it lies on the other side), ``not supported`` (it contains no effect), ``not evaluated`` (the
sweep lacks a method or the pairs for an interval). A supported reduction also says whether the
paper's figure lies in the interval.
Reductions are the report's (``1 - mean_g(mean ours) / mean_g(mean other)``, paired bootstrap
over scenarios, the report's ``_reduction_intervals``); orientation is the geodesic error the
paper defines (not symmetry-aware). Paired differences are per scenario (geometry, pose, seed).
"""

from __future__ import annotations

from bctoolkit.experiments import stats
from bctoolkit.experiments.pairing import by_scenario, paired_values

__all__ = ["PAPER_REDUCTIONS", "paper_claims", "claims_markdown"]

#: (over, geometry or None = averaged over geometries, metric, the paper's reduction), Sec. VI
PAPER_REDUCTIONS = (
    ("vision", None, "add_s", 0.358), ("vision", None, "pos", 0.463),
    ("vision", None, "ori", 0.671),
    ("vision", "rectangle_teeth", "add_s", 0.375), ("vision", "rectangle_teeth", "pos", 0.415),
    ("vision", "rectangle_teeth", "ori", 0.769),
    ("vision", "ellipse_teeth", "add_s", 0.426), ("vision", "ellipse_teeth", "pos", 0.652),
    ("vision", "ellipse_teeth", "ori", 0.669),
    ("parametric", None, "add_s", 0.285), ("parametric", None, "pos", 0.308),
    ("parametric", None, "ori", 0.617),
    ("parametric", "rectangle_teeth", "ori", 0.734), ("parametric", "ellipse_teeth", "ori", 0.684),
)
METRIC_NAMES = {"add_s": "ADD-S", "pos": "position error", "ori": "orientation error"}
SEVERAL = 2  # "in several geometries": at least this many


def _side(ci, better_is_positive: bool) -> str:
    """supported / contradicted / not supported for an interval of an effect; not evaluated
    without one (the sweep lacks a method, or has fewer than 2 pairs)."""
    if ci is None:
        return "not evaluated"
    side = stats.verdict(ci)  # "a": below zero, "b": above zero
    good, bad = ("b", "a") if better_is_positive else ("a", "b")
    return {good: "supported", bad: "contradicted"}.get(side, "not supported")


def _magnitude(ci, paper: float) -> str:
    """Where the paper's figure lies against the interval of a supported effect."""
    lo, hi = ci
    if lo <= paper <= hi:
        return "the paper's figure is in the interval"
    return "larger than the paper's" if lo > paper else "smaller than the paper's"


def _reduction_claim(head: dict, rep: dict, over: str, g, metric: str, paper: float) -> dict:
    """One 'BC-IG reduces <metric> over <other> [on g] by <paper>' claim."""
    other = rep["vision_baseline"] if over == "vision" else rep["parametric"]
    where = f" on {g}" if g else " averaged over the geometries"
    text = f"{rep['ours']} reduces {METRIC_NAMES[metric]} over {other}{where} by {paper:.1%}"
    entry = (head.get("over") or {}).get(other) or {}
    if g is None:
        value, ci = entry.get(metric), (entry.get("ci") or {}).get(metric)
    else:
        value = (entry.get("per_geometry") or {}).get(g, {}).get(metric)
        ci = (entry.get("per_geometry_ci") or {}).get(g, {}).get(metric)
    verdict = _side(ci, True)
    out = {"claim": text, "source": "Sec. VI, Table I", "paper": paper, "value": value, "ci": ci,
           "verdict": verdict}
    if verdict == "supported":
        out["magnitude"] = _magnitude(ci, paper)
    if metric == "ori":  # the symmetry-aware error beside the geodesic one the paper defines
        sym = (entry.get("per_geometry") or {}).get(g, {}) if g else entry
        sym_ci = ((entry.get("per_geometry_ci") or {}).get(g, {}) if g
                  else entry.get("ci") or {}).get("ori_sym")
        out["ori_sym"] = {"value": sym.get("ori_sym"), "ci": sym_ci}
    return out


def _every_geometry_claim(head: dict, rep: dict) -> dict:
    """'BC-IG outperforms Man-UKF across all geometries' (ADD-S, paired per geometry)."""
    other = rep["parametric"]
    cells = ((head.get("paired") or {}).get(other) or {}).get("add_s") or {}
    per = {g: c.get("verdict", "none") for g, c in cells.items() if g != "all"}
    if not per:
        verdict = "not evaluated"
    elif all(v == "ours" for v in per.values()):
        verdict = "supported"
    elif any(v == "other" for v in per.values()):
        verdict = "contradicted"
    else:
        verdict = "not supported"
    return {"claim": f"{rep['ours']} outperforms {other} on ADD-S across all geometries",
            "source": "Sec. VI, Table I", "paper": None, "per_geometry": per, "verdict": verdict}


def _paired(scen: dict, rep: dict, a: str, b: str, key: str, scale: float, g, label: str):
    """The paired difference a - b of ``key`` (× ``scale``) on ``g`` (None: all)."""
    x, y, _ = paired_values(scen, a, b, key, scale, g)
    rng = stats.stat_rng(rep["bootstrap_seed"], "claim", label, a, b, g)
    return stats.paired_difference(x, y, rng, rep["confidence"], rep["bootstrap_resamples"])


def _policy_claim(scen: dict, rep: dict, geoms: list, key: str, lower_is_better: bool,
                  text: str, source: str) -> dict:
    """'IG does better than MAP and TS on <key> in several geometries': per geometry the paired
    difference IG - MAP and IG - TS; supported where both favour IG on ≥ SEVERAL geometries."""
    ours, others = rep["ours"], [rep["map_variant"], rep["ts_variant"]]
    if not all(m in scen for m in [ours, *others]):
        return {"claim": text, "source": source, "paper": None, "verdict": "not evaluated",
                "why": "the sweep lacks " + ", ".join(m for m in [ours, *others] if m not in scen)}
    per, wins, losses = {}, [], []
    for g in geoms:
        cells = {o: _paired(scen, rep, ours, o, key, 1.0, g, text) for o in others}
        per[g] = {o: {"mean": c["mean"], "ci": c["ci"], "n": c["n"]} for o, c in cells.items()}
        sides = [_side(c["ci"], not lower_is_better) for c in cells.values()]
        if all(s == "supported" for s in sides):
            wins.append(g)
        if any(s == "contradicted" for s in sides):
            losses.append(g)
    verdict = ("supported" if len(wins) >= SEVERAL else
               "contradicted" if len(losses) >= SEVERAL else "not supported")
    return {"claim": text, "source": source, "paper": None, "per_geometry": per,
            "better_on": wins, "worse_on": losses, "verdict": verdict}


def _abstract_claim(scen: dict, rep: dict) -> dict:
    """'improves insertion success over vision-only inference by 30 %' (percentage points,
    paired over scenarios; the abstract pools simulation and the real robot)."""
    ours, other = rep["ours"], rep["vision_baseline"]
    text = f"{ours} improves insertion success over {other} by 30 points"
    if ours not in scen or other not in scen:
        return {"claim": text, "source": "abstract", "paper": 0.30, "verdict": "not evaluated"}
    d = _paired(scen, rep, ours, other, "inserted", 1.0, None, text)
    out = {"claim": text, "source": "abstract (simulation part)", "paper": 0.30,
           "value": d["mean"], "ci": d["ci"], "verdict": _side(d["ci"], True)}
    if out["verdict"] == "supported":
        out["magnitude"] = _magnitude(d["ci"], 0.30)
    return out


def paper_claims(data: dict, head: dict) -> list[dict]:
    """Every simulation claim of the paper with the sweep's verdict (module docstring)."""
    rep = data["report"]
    scen = by_scenario(data)
    out = [_reduction_claim(head, rep, *c) for c in PAPER_REDUCTIONS]
    out.append(_every_geometry_claim(head, rep))
    geoms = list(data["geometries"])
    for key, name, source in (("probes_to_add_2mm", "ADD", "Fig. 6 caption"),
                              ("probes_to_add_s_2mm", "ADD-S", "Sec. VI on Fig. 6")):
        out.append(_policy_claim(
            scen, rep, geoms, key, True,
            f"{rep['ours']} reaches {name} ≤ 2 mm with fewer probes than {rep['map_variant']} "
            f"and {rep['ts_variant']} in several geometries (scenarios where both reached it)",
            source))
    out.append(_policy_claim(
        scen, rep, geoms, "inserted", False,
        f"{rep['ours']} inserts more often than {rep['map_variant']} and {rep['ts_variant']} in "
        "several geometries", "Fig. 6, bottom"))
    ori = _paired(scen, rep, rep["ours"], rep["map_variant"], "rot_err_sym_rad", 57.29577951308232,
                  None, "fig5") if rep["map_variant"] in scen and rep["ours"] in scen else None
    out.append({"claim": f"{rep['ours']} resolves orientation (symmetry-aware error) better than "
                         f"{rep['map_variant']}", "source": "Fig. 5 (one scenario there)",
                "paper": None, "value": ori and ori["mean"], "ci": ori and ori["ci"],
                "verdict": _side(ori and ori["ci"], False)})
    out.append(_abstract_claim(scen, rep))
    return out


def _value_text(c: dict) -> str:
    v, ci = c.get("value"), c.get("ci")
    if v is None:
        return "–"
    f = (lambda x: f"{x:.1%}") if c.get("paper") is not None else (lambda x: f"{x:+.2f}")
    return f(v) + (f" [{f(ci[0])}, {f(ci[1])}]" if ci else "")


def _detail(c: dict) -> str:
    sym = c.get("ori_sym")
    if sym is not None:
        v, ci = sym["value"], sym["ci"]
        txt = "–" if v is None else f"{v:.1%}" + (f" [{ci[0]:.1%}, {ci[1]:.1%}]" if ci else "")
        return "; ".join(x for x in (c.get("magnitude"), f"symmetry-aware: {txt}") if x)
    if "magnitude" in c:
        return c["magnitude"]
    if "per_geometry" in c and "better_on" not in c:
        return ", ".join(f"{g}: {v}" for g, v in c["per_geometry"].items())
    if "better_on" in c:
        return (f"better on {', '.join(c['better_on']) or 'none'}; "
                f"worse on {', '.join(c['worse_on']) or 'none'}")
    return c.get("why", "")


def claims_markdown(claims: list[dict]) -> list[str]:
    """The report section: one row per claim."""
    lines = ["## The paper's claims, checked on this sweep", "",
             "Verdict from the 95 % interval: supported (on the claimed side of no effect), "
             "contradicted (on the other side), not supported (it contains no effect), not "
             "evaluated (a method or the pairs missing). "
             "Per-geometry cells: paired verdicts, `ours` = the claimed method better.", "",
             "| claim | source | paper | this sweep [95 %] | verdict | detail |",
             "|---|---|---|---|---|---|"]
    for c in claims:
        paper = "–" if c.get("paper") is None else f"{c['paper']:.1%}"
        lines.append(f"| {c['claim']} | {c['source']} | {paper} | {_value_text(c)} | "
                     f"**{c['verdict']}** | {_detail(c)} |")
    return lines + [""]
