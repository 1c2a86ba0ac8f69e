"""Reports from a sweep's ``results.jsonl``: the paper's Table I and Table II-style insertion
success, the headline relative improvements, and the figures (Fig. 4, 5, 6-style and the
particle belief over the depth image, drawn by :mod:`bctoolkit.experiments.plots`).

Files written into the sweep directory:

- ``episodes.csv``: one row per finished episode (:func:`episode_row`: scenario, errors in
  mm and degrees, insertion, probes, modes), for paired analyses outside the report;
- ``table1.csv``: one row per geometry × method with columns :data:`TABLE1_COLUMNS`
  (converged = after the last measurement; mm and degrees; std is the sample standard
  deviation, ddof = 1, over episodes = poses × seeds; 0 for a single episode; median; the
  95 % bootstrap interval of the mean; insertion k/n with Wilson intervals);
- ``headline.json``: relative reductions (fractions) of ADD-S, position and orientation error
  of ``ours`` (BC-IG) over the vision baseline (BCv-SMC) and the parametric one (Man-UKF):
  ``1 - mean_g(ours) / mean_g(other)`` with ``mean_g`` the mean over geometries of the
  per-geometry means (as the paper's "average over geometries"), per-geometry ones too, each
  with its paired bootstrap interval; ``ours`` against every other method paired per scenario
  (``paired``: mean difference, interval, Wilcoxon p, verdict); the targets with met / not
  met; the hold-out check (``holdout``, :mod:`bctoolkit.experiments.holdout`);
- ``report.md``; figures ``fig4_convergence.png``, ``fig5_ig_vs_map.png``,
  ``fig6_probes_insertion.png``, ``convergence_mean.png``, ``belief_depth.png``.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml
from pydantic import ValidationError

from bctoolkit.core.config import plugin_class
from bctoolkit.core.errors import BctoolkitError, ConfigError
from bctoolkit.experiments import claims, stats
from bctoolkit.experiments import holdout as ho
from bctoolkit.experiments.pairing import by_scenario, paired_values
from bctoolkit.experiments.store import (
    ARCHIVE_FILE,
    latest_by_key,
    read_records,
    results_path,
    to_jsonable,
    write_archive,
)
from bctoolkit.experiments.summary import probes_to

__all__ = ["TABLE1_COLUMNS", "load", "table1", "headline", "write_report", "cli_report",
           "config_differences", "what_ran_markdown", "with_section_defaults"]

ERROR_COLUMNS = (("add_s", "add_s_mm"), ("pos", "pos_mm"), ("ori", "ori_deg"),
                 ("ori_sym", "ori_sym_deg"))
TABLE1_COLUMNS = ("geometry", "method", "n",
                  *(f"{c}_{s}" for _, c in ERROR_COLUMNS
                    for s in ("mean", "std", "median", "ci_lo", "ci_hi")),
                  "insert_success", "insert_n", "insert_ci_lo", "insert_ci_hi",
                  "insert_first_success", "insert_first_ci_lo", "insert_first_ci_hi")
METRICS = {"add_s": ("add_s_m", 1e3), "pos": ("pos_err_m", 1e3),
           "ori": ("rot_err_rad", 180 / math.pi), "ori_sym": ("rot_err_sym_rad", 180 / math.pi)}
MEAN_COLUMNS = {"add_s": "add_s_mm_mean", "pos": "pos_mm_mean", "ori": "ori_deg_mean",
                "ori_sym": "ori_sym_deg_mean"}
DEFAULT_REPORT = {"ours": "BC-IG", "vision_baseline": "BCv-SMC", "parametric": "Man-UKF",
                  "others": ["GTSAM", "ICP"], "map_variant": "BC-MAP", "ts_variant": "BC-TS",
                  "example_geometry": None,
                  "insert_target": 0.9, "reduction_target": 0.3, "belief_steps": None,
                  "probes_threshold_mm": 2.0, "paper_variant": "BC-IG (paper)",
                  "confidence": stats.CONFIDENCE, "bootstrap_resamples": stats.N_RESAMPLES,
                  "bootstrap_seed": 0}
#: episode keys that vary within a method (the scenario of each job), left out of the diff
SCENARIO_KEYS = ("seed", "name", "scenario.hole_pose", "scenario.geometry")


# ----------------------------------------------------------------------------- loading
def load(directory: str | Path, complete_only: bool = True) -> dict:
    """Records (latest per key), split into ok / failed, plus the sweep description. With the
    sweep's ``jobs.json``: only this sweep's records, and (``complete_only``) only scenarios
    that every method has finished."""
    d = Path(directory)
    path = results_path(d)
    if not path.is_file():
        raise ConfigError(f"{path} does not exist (nor its archive {ARCHIVE_FILE}): run "
                          f"`bctoolkit ablate CONFIG --out {d}` first")
    recs = list(latest_by_key(read_records(path)).values())
    sweep = _read_side_file(d / "sweep.yaml", yaml.safe_load, dict) or {}
    rep = dict(DEFAULT_REPORT)
    rep.update(sweep.get("report") or {})
    n_other = n_incomplete = 0
    jobs = _read_side_file(d / "jobs.json", json.loads, list)
    if jobs is not None:
        keep = {j["key"] for j in jobs}
        n_other = sum(1 for r in recs if r["key"] not in keep)
        recs = [r for r in recs if r["key"] in keep]
        if complete_only:
            recs, n_incomplete = _complete_scenarios(recs, jobs)
    methods = list((sweep.get("resolved") or {}).get("methods") or [])
    geoms: list[str] = []
    for r in recs:
        if r.get("method") not in methods:
            methods.append(r.get("method"))
        if r.get("geometry") not in geoms:
            geoms.append(r.get("geometry"))
    return {"dir": d, "ok": [r for r in recs if r.get("status") == "ok"],
            "failed": [r for r in recs if r.get("status") != "ok"], "sweep": sweep,
            "report": rep, "methods": methods, "geometries": geoms, "n_other": n_other,
            "n_incomplete": n_incomplete,
            # a committed directory keeps sweep.yaml but not jobs.json: its recorded job count
            "n_jobs": len(jobs) if jobs is not None else
            (sweep.get("resolved") or {}).get("num_jobs")}


def _read_side_file(path: Path, parse, kind: type):
    """``parse`` of the text of a sweep's ``sweep.yaml`` / ``jobs.json``; None if absent; a
    :class:`ConfigError` naming the file and the fix if it is unreadable."""
    if not path.is_file():
        return None
    try:
        data = parse(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, yaml.YAMLError) as e:
        raise ConfigError(f"{path} is unreadable ({type(e).__name__}: {' '.join(str(e).split())})"
                          f"; rerun the sweep's `bctoolkit ablate` command on this directory to "
                          f"rewrite it (finished episodes are kept)") from None
    if data is not None and not isinstance(data, kind):
        raise ConfigError(f"{path} does not hold a sweep's {path.name}; rerun the sweep's "
                          f"`bctoolkit ablate` command on this directory to rewrite it")
    return data


def _complete_scenarios(recs: list[dict], jobs: list[dict]) -> tuple[list[dict], int]:
    """The records of scenarios (geometry, pose, seed) that every method has a record for, so
    that methods are compared on the same scenarios; and how many scenarios are incomplete."""
    have = {r["key"] for r in recs}
    scenarios = defaultdict(list)
    for j in jobs:
        scenarios[(j.get("geometry_index", j["geometry"]), j["pose_index"], j["seed"])].append(
            j["key"])
    done = {k for ks in scenarios.values() if all(k in have for k in ks) for k in ks}
    n_incomplete = sum(1 for ks in scenarios.values()
                       if any(k in have for k in ks) and not all(k in have for k in ks))
    return [r for r in recs if r["key"] in done], n_incomplete


def _group(recs):
    g = defaultdict(list)
    for r in recs:
        g[(r["geometry"], r["method"])].append(r)
    return g


def _stats(vals):
    a = np.asarray([v for v in vals if v is not None], dtype=np.float64)
    if a.size == 0:
        return None, None
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0


# ----------------------------------------------------------------------------- tables
def table1(data: dict) -> list[dict]:
    """Rows of Table I + insertion success, in geometry then method order: per error column
    mean, std, median and the bootstrap interval of the mean; insertion k/n (within the
    attempts and at the first) with Wilson intervals."""
    groups = _group(data["ok"])
    rep = data["report"]
    rows = []
    for g in data["geometries"]:
        for m in data["methods"]:
            rs = groups.get((g, m), [])
            if not rs:
                continue
            row: dict = {"geometry": g, "method": m, "n": len(rs)}
            for short, col in ERROR_COLUMNS:
                key, scale = METRICS[short]
                row.update(_error_cells(rep, col, [r["summary"].get(key) for r in rs], scale,
                                        (m, g)))
            row.update(_insertion_cells(rep, [r["summary"] for r in rs]))
            rows.append(row)
    return rows


def _error_cells(rep: dict, col: str, vals: list, scale: float, label: tuple) -> dict:
    """``<col>_mean / _std / _median / _ci_lo / _ci_hi`` of one cell's values × ``scale``."""
    x = [None if v is None else v * scale for v in vals]
    mu, sd = _stats(x)
    ci = stats.mean_ci(x, stats.stat_rng(rep["bootstrap_seed"], *label, col),
                       rep["confidence"], rep["bootstrap_resamples"])["ci"]
    return {col + "_mean": mu, col + "_std": sd, col + "_median": stats.median(x),
            col + "_ci_lo": None if ci is None else ci[0],
            col + "_ci_hi": None if ci is None else ci[1]}


def _insertion_cells(rep: dict, summaries: list[dict]) -> dict:
    """Insertion k/n within the attempts (``inserted``) and at the first attempt
    (``inserted_first_attempt``), each with its Wilson interval."""
    ins = [s for s in summaries if s.get("inserted") is not None]
    k = int(sum(bool(s["inserted"]) for s in ins))
    k1 = int(sum(bool(s.get("inserted_first_attempt", s["inserted"])) for s in ins))
    ci = stats.wilson_interval(k, len(ins), rep["confidence"])
    ci1 = stats.wilson_interval(k1, len(ins), rep["confidence"])
    return {"insert_success": k, "insert_n": len(ins),
            "insert_ci_lo": None if ci is None else ci[0],
            "insert_ci_hi": None if ci is None else ci[1],
            "insert_first_success": k1,
            "insert_first_ci_lo": None if ci1 is None else ci1[0],
            "insert_first_ci_hi": None if ci1 is None else ci1[1]}


def _mean_of(rows, method, col, geoms):
    vals = [r[col] for r in rows
            if r["method"] == method and r["geometry"] in geoms and r[col] is not None]
    return float(np.mean(vals)) if len(vals) == len(geoms) and vals else None


#: error metrics compared pair-wise (summary key, scale to mm / degrees)
PAIRED_METRICS = {"add_s": METRICS["add_s"], "pos": METRICS["pos"],
                  "ori_sym": METRICS["ori_sym"]}


def paired_comparisons(data: dict) -> dict:
    """``ours`` against every other method, paired per scenario (geometry, pose, seed): per
    metric, per geometry and over all, the mean difference ours - other (mm / °), its
    bootstrap interval, the Wilcoxon p-value and the verdict (:func:`stats.verdict`)."""
    rep = data["report"]
    ours, scen = rep["ours"], by_scenario(data)
    out: dict = {}
    if ours not in scen:
        return out
    for other in data["methods"]:
        if other == ours or other not in scen:
            continue
        entry: dict = {}
        for name, (key, scale) in PAIRED_METRICS.items():
            entry[name] = {g: _paired_cell(rep, scen, ours, other, key, scale, g, name)
                           for g in [*data["geometries"], None]}
            entry[name]["all"] = entry[name].pop(None)
        out[other] = entry
    return to_jsonable(out)


def _paired_cell(rep, scen, ours, other, key, scale, geometry, name) -> dict:
    """One paired comparison (see :func:`paired_comparisons`)."""
    a, b, _ = paired_values(scen, ours, other, key, scale, geometry)
    rng = stats.stat_rng(rep["bootstrap_seed"], "paired", ours, other, name, geometry)
    d = stats.paired_difference(a, b, rng, rep["confidence"], rep["bootstrap_resamples"])
    d["verdict"] = {"a": "ours", "b": "other", "none": "none"}[stats.verdict(d["ci"])]
    return d


def headline(rows: list[dict], rep: dict, data: dict | None = None) -> dict:
    """Relative reductions of ``ours`` over the vision-only and parametric baselines (with
    paired bootstrap intervals when the episodes, ``data``, are given), the paired
    comparisons against every method, and the report's targets (met / not met / not
    evaluated)."""
    rep = dict(DEFAULT_REPORT) | dict(rep)
    ours = rep["ours"]
    by = {(r["geometry"], r["method"]): r for r in rows}
    out: dict = {"ours": ours, "confidence": rep["confidence"], "over": {}, "targets": {}}
    for other in (rep["vision_baseline"], rep["parametric"]):
        out["over"][other] = _reductions(rows, by, ours, other)
        if out["over"][other] and data is not None:
            _reduction_intervals(out["over"][other], data, rep, ours, other)
    out["paired"] = paired_comparisons(data) if data is not None else {}
    out["targets"] = _targets(rows, rep, out["over"], out["paired"])
    return to_jsonable(out)


def _reductions(rows, by, ours, other) -> dict | None:
    """1 - mean(ours) / mean(other) per metric, over the geometries both ran, and per
    geometry; None if they share none."""
    geoms = [g for (g, m) in by if m == ours and (g, other) in by]
    if not geoms:
        return None
    entry: dict = {"geometries": geoms, "per_geometry": {}}
    for name, col in MEAN_COLUMNS.items():
        a, b = _mean_of(rows, ours, col, geoms), _mean_of(rows, other, col, geoms)
        entry[name] = None if a is None or not b else 1.0 - a / b
    for g in geoms:
        entry["per_geometry"][g] = {
            name: (1.0 - by[(g, ours)][col] / by[(g, other)][col]) if by[(g, other)][col] else None
            for name, col in MEAN_COLUMNS.items()}
    return entry


def _reduction_intervals(entry: dict, data: dict, rep: dict, ours: str, other: str) -> None:
    """Add ``ci`` (per metric, over the geometries) and ``per_geometry_ci`` to a reduction
    entry: paired bootstrap over the scenarios both methods ran
    (:func:`stats.reduction_ci`)."""
    scen = by_scenario(data)
    entry["ci"], entry["per_geometry_ci"] = {}, {g: {} for g in entry["geometries"]}
    for name in MEAN_COLUMNS:
        key, scale = METRICS[name]
        for g in [None, *entry["geometries"]]:
            a, b, grp = paired_values(scen, ours, other, key, scale, g)
            keep = [i for i, gi in enumerate(grp) if gi in entry["geometries"]
                    and a[i] is not None and b[i] is not None]
            rng = stats.stat_rng(rep["bootstrap_seed"], "reduction", ours, other, name, g)
            r = stats.reduction_ci([a[i] for i in keep], [b[i] for i in keep],
                                   [grp[i] for i in keep], rng, rep["confidence"],
                                   rep["bootstrap_resamples"])
            if g is None:
                entry["ci"][name] = r["ci"]
            else:
                entry["per_geometry_ci"][g][name] = r["ci"]


def _targets(rows, rep, over, paired) -> dict:
    """ADD-S reduction over the vision baseline (point value and interval), ``ours``
    significantly better on ADD-S than each other method on every geometry (paired interval
    below zero), and the insertion rate of ``ours`` (Wilson interval), each with its target
    and met / not met."""
    ours = rep["ours"]
    t: dict = {}
    vb = over.get(rep["vision_baseline"])
    value = None if not vb else vb["add_s"]
    ci = (vb.get("ci") or {}).get("add_s") if vb else None
    t["add_s_reduction_vs_vision"] = {
        "target": rep["reduction_target"], "value": value, "ci": ci,
        "met": None if value is None else bool(value >= rep["reduction_target"]),
        "met_with_confidence": None if ci is None else bool(ci[0] >= rep["reduction_target"])}
    better = {}
    for other in [rep["parametric"], *rep["others"]]:
        cmp = (paired.get(other) or {}).get("add_s")
        if not cmp:
            better[other] = {"met": None, "note": "not in this sweep (or no successful episode)"}
            continue
        per = {g: c["verdict"] for g, c in cmp.items() if g != "all" and c["n"]}
        better[other] = {"met": bool(per) and all(v == "ours" for v in per.values()),
                         "per_geometry": per, "all": cmp["all"]["verdict"]}
    t["significantly_better_on_add_s_every_geometry"] = better
    ours_rows = [r for r in rows if r["method"] == ours]
    k = sum(r["insert_success"] for r in ours_rows)
    n = sum(r["insert_n"] for r in ours_rows)
    t["insertion_rate"] = {"target": rep["insert_target"], "value": (k / n) if n else None,
                           "k": k, "n": n, "ci": stats.wilson_interval(k, n, rep["confidence"]),
                           "met": None if not n else bool(k / n >= rep["insert_target"])}
    return t


# ----------------------------------------------------------------------------- markdown
def _f(v, nd=2):
    return "–" if v is None else f"{v:.{nd}f}"


def _pm(row, col, nd=2):
    return f"{_f(row[col + '_mean'], nd)} ± {_f(row[col + '_std'], nd)}"


def _mci(row, col, nd=2):
    """``mean [lo, hi]`` of a Table I cell (no interval for a single episode)."""
    lo, hi = row.get(col + "_ci_lo"), row.get(col + "_ci_hi")
    ci = "" if lo is None or hi is None else f" [{_f(lo, nd)}, {_f(hi, nd)}]"
    return f"{_f(row[col + '_mean'], nd)}{ci}"


def _pct(v):
    return "–" if v is None else f"{100 * v:.1f}%"


def _met(met):
    return "not evaluated" if met is None else ("**met**" if met else "**not met**")


def _markdown(data, rows, head, figs) -> str:
    """report.md: overview, protocol, Table I (two layouts), Table II, headline, targets,
    probes to threshold, modes, wall times, failures, figures."""
    rep = data["report"]
    sections = [_md_overview(data), _md_protocol(data, head.get("holdout")),
                _md_table1(data, rows),
                what_ran_markdown(data), _md_table1_paper_layout(data, rows),
                _md_table2(data, rows),
                _md_headline(rep, head), _md_paired(rep, head), _md_targets(rep, head),
                claims.claims_markdown(head.get("claims") or []), _md_probes_to(data, rep),
                _md_modes(data), _md_wall_time(data), _md_failures(data), _md_figures(figs)]
    return "\n".join(line for section in sections for line in section)


def _md_overview(data) -> list[str]:
    """Title, episode counts, code versions, budgets."""
    sw = data["sweep"]
    lines = [f"# Report: {sw.get('name', data['dir'].name)}", ""]
    n_ok, n_fail = len(data["ok"]), len(data["failed"])
    text = (f"{n_ok} episodes succeeded, {n_fail} failed"
            + (f" (of {data['n_jobs']} in the sweep)" if data.get("n_jobs") else "")
            + f"; methods {', '.join(map(str, data['methods']))}; "
            f"geometries {', '.join(map(str, data['geometries']))}.")
    if data.get("n_other"):
        text += (f" {data['n_other']} records of other sweep configurations in the same results "
                 f"file are not counted.")
    if data.get("n_incomplete"):
        text += (f" {data['n_incomplete']} scenarios (geometry, pose, seed) that not every "
                 f"method has finished yet are left out, so that all methods are compared on "
                 f"the same scenarios.")
    lines += [text, ""]
    codes = defaultdict(int)
    for r in data["ok"] + data["failed"]:
        codes[r.get("code", "unknown")] += 1
    if codes:
        by_count = sorted(codes.items(), key=lambda kv: -kv[1])
        lines += ["Code: " + ", ".join(f"`{c}` ({n} episodes)" for c, n in by_count)
                  + " (git commit of bctoolkit each episode ran on; `-dirty`: with uncommitted "
                  "changes).", ""]
    if sw:
        ep = (sw.get("episode") or {})
        lines += [f"Budgets (sweep overrides of the base episode): `{json.dumps(ep)}`.", ""]
    return lines


def _md_protocol(data: dict, check: dict | None) -> list[str]:
    """The table's poses and seeds, the tuning set its config declares, and the hold-out
    check against the tuning manifests (:func:`holdout.holdout_check`)."""
    sw = data["sweep"]
    res = sw.get("resolved") or {}
    poses = sw.get("poses") or {}
    tun = ((sw.get("protocol") or {}).get("tuning")) or {}
    seeds = sw.get("seeds") or sorted({r["seed"] for r in data["ok"] + data["failed"]})
    lines = ["## Protocol: tuning vs. table", ""]
    if not sw:
        lines += ["No `sweep.yaml` beside the results: the table's poses and seeds are not "
                  "recorded for this directory.", ""]
    else:
        n_table = len(res.get("table_poses") or [])
        if poses.get("explicit") is not None:
            src = f"{n_table} poses listed explicitly in the sweep config"
        else:
            src = (f"{n_table} poses sampled uniformly in the prior bounds from pose seed "
                   f"{poses.get('seed')}")
        lines.append(f"- **Table**: {src}; inference seeds {list(seeds)}.")
        if tun:
            lines.append(f"- **Tuning set declared** in the config (`protocol.tuning`, not a "
                         f"check): {tun.get('count')} poses from pose seed "
                         f"{tun.get('pose_seed')}, inference seeds {tun.get('seeds')}.")
    return lines + _md_holdout(check) + [""]


def _md_holdout(check: dict | None) -> list[str]:
    """The hold-out check's result: passed (with the manifests it read), FAILED (with the
    overlapping pairs) or not checked."""
    if not check:
        return ["- **Hold-out: not checked**: no tuning manifest was given (`bctoolkit report "
                 "DIR --holdout TUNING_DIR`, or `protocol.tuning_manifests` in the sweep "
                 "config), so this report makes no claim about which scenarios the parameters "
                 "were tuned on."]
    files = ", ".join(f"`{m}`" for m in check["manifests"])
    near = check.get("closest")
    dist = ("" if near is None else
            f" Least distances: position {check['min_pos_mm']:.2f} mm, yaw "
            f"{check['min_yaw_deg']:.2f}° (each over all pairs); closest pair "
            f"{near['pos_mm']:.2f} mm / {near['yaw_deg']:.2f}° (table {near['table']['geometry']}"
            f" seed {near['table']['seed']} vs tuning {near['tuning']['geometry']} seed "
            f"{near['tuning']['seed']}). Yaw is compared modulo the symmetry both "
            f"geometries share (360°/gcd of their yaw symmetry orders).")
    head = (f"{check['n_table']} table scenarios against {check['n_tuning']} tuning scenarios "
            f"of {files}; fails if a pair lies within {check['pos_tol_mm']:g} mm and "
            f"{check['yaw_tol_deg']:g}° or a seed is shared.")
    if check["passed"]:
        return [f"- **Hold-out: passed.** {head}{dist} No shared seeds.",
                f"- Every parameter was tuned only on the scenarios of {files} "
                f"(sweeps {', '.join(map(str, check['tuning_sweeps']))}), none of which lies "
                f"within the tolerances of a table scenario."]
    lines = [f"- **Hold-out: FAILED.** {head}{dist}",
             f"  - shared seeds: {check['shared_seeds'] or 'none'}; scenario pairs within the "
             f"tolerances: {check.get('n_overlaps', 0)}."]
    for o in check.get("overlaps", [])[:5]:
        lines.append(f"  - table {o['table']['geometry']} X_WO = {o['table']['X_WO']} seed "
                     f"{o['table']['seed']} vs tuning {o['tuning']['geometry']} X_WO = "
                     f"{o['tuning']['X_WO']} seed {o['tuning']['seed']}: {o['pos_mm']:.2f} mm, "
                     f"{o['yaw_deg']:.2f}°")
    lines.append("  - This table is NOT held out from tuning: rerun it on other poses "
                 "(`poses.seed`) and seeds, or tune on a disjoint set.")
    return lines


def _md_table1(data, rows) -> list[str]:
    """Table I, one row per geometry × method (mean [95 % bootstrap interval], ADD-S median),
    and methods that never ran."""
    lines = ["## Table I: converged pose error (mean [95 % bootstrap interval of the mean] over "
             "poses × seeds; ADD-S median; std in table1.csv)", "",
             "| geometry | method | n | ADD-S (mm) | ADD-S median | pos (mm) | ori (°) "
             "| ori sym-aware (°) | insertion |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['geometry']} | {r['method']} | {r['n']} | {_mci(r, 'add_s_mm')} | "
                     f"{_f(r['add_s_mm_median'])} | {_mci(r, 'pos_mm')} | "
                     f"{_mci(r, 'ori_deg', 1)} | {_mci(r, 'ori_sym_deg', 1)} "
                     f"| {_insert_cell(r)} |")
    done = {(r["geometry"], r["method"]) for r in rows}
    for (g, m), rs in _group(data["failed"]).items():
        if (g, m) not in done:
            error = rs[0].get("error", "?")[:90].replace("|", "/")
            lines.append(f"| {g} | {m} | 0 | not run: {error} | | | | | |")
    lines.append("")
    return lines


# ----------------------------------------------------------------------------- what ran
def _flatten(d, prefix: str = "") -> dict:
    """Nested mappings -> {dotted key: leaf value} (lists are leaves)."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + ".") if v else {key: {}})
        else:
            out[key] = v
    return out


def _skip(key: str, skip: tuple[str, ...]) -> bool:
    return any(key == s or key.startswith(s + ".") for s in skip)


def config_differences(resolved: dict, reference: dict,
                       skip: tuple[str, ...] = SCENARIO_KEYS) -> list[tuple[str, object, object]]:
    """(dotted key, value, reference value) for every leaf where two resolved episode configs
    differ, in key order; a leaf one of them lacks has the value None. A plugin section whose
    ``kind`` differs is one entry (``<section>.kind``): its other fields do not compare. Keys
    under ``skip`` (default: the scenario each job varies) are left out."""
    a, b = _flatten(resolved), _flatten(reference)
    keys = set(a) | set(b)
    kinds = [k[: -len(".kind")] for k in keys if k.endswith(".kind") and a.get(k) != b.get(k)]
    out = []
    for k in sorted(keys):
        if _skip(k, skip) or a.get(k) == b.get(k):
            continue
        if any(k.startswith(s + ".") and k != s + ".kind" for s in kinds):
            continue  # inside a section of another plugin: only its kind compares
        out.append((k, a.get(k), b.get(k)))
    return out


#: plugin kinds whose sections a resolved config keeps as written (PluginSection)
SECTION_KINDS = ("likelihood", "contact_model", "renderer")


def _section_defaults(d: dict) -> dict | None:
    """A nested plugin section with its plugin's defaults filled in; None if no plugin of
    ``SECTION_KINDS`` has that ``kind`` or the section does not validate."""
    for kind in SECTION_KINDS:
        try:
            cls = plugin_class(kind, d["kind"])
            return cls.Config.model_validate(d).model_dump(mode="json")
        except (BctoolkitError, ValidationError, AttributeError, KeyError):
            continue
    return None


def with_section_defaults(cfg, top: bool = True):
    """A resolved config with every nested plugin section (kept as written, e.g. the SMC's
    ``joint_likelihood: {kind: joint}``) expanded to its plugin's full config, so that two
    configs compare by value, not by what was written."""
    if not isinstance(cfg, dict):
        return cfg
    if not top and isinstance(cfg.get("kind"), str):
        cfg = _section_defaults(cfg) or cfg
    return {k: with_section_defaults(v, top=False) for k, v in cfg.items()}


def _method_configs(data: dict) -> dict[str, dict]:
    """One resolved episode config per method (its first job), from ``sweep.yaml``."""
    configs = ((data.get("sweep") or {}).get("resolved") or {}).get("method_configs")
    if not isinstance(configs, dict):
        return {}
    return {m: with_section_defaults(c) for m, c in configs.items()}


def what_ran_markdown(data) -> list[str]:
    """Under the table: each method's resolved-config differences from the paper preset (the
    ``report.paper_variant`` method's resolved config in this sweep)."""
    paper = data["report"].get("paper_variant") or DEFAULT_REPORT["paper_variant"]
    cfgs = _method_configs(data)
    lines = [f"### What ran: each method's differences from the paper preset (`{paper}`)", ""]
    if not cfgs:
        return lines + ["This sweep's `sweep.yaml` records no resolved configs (a sweep run "
                        "before they were recorded): rerun its `bctoolkit ablate` command "
                        "(finished episodes are kept) to list them.", ""]
    if paper not in cfgs:
        return lines + [f"This sweep has no `{paper}` variant (the paper preset, "
                        "`preset: presets/paper.yaml`), so the methods are not compared to it; "
                        "docs/paper-map.md lists the defaults that differ from the paper.", ""]
    lines += ["Resolved config keys whose value differs from the paper-preset variant's (the "
              "scenario keys each job varies left out); docs/paper-map.md says why each "
              "default differs and what turning it off measured.", ""]
    for m in data["methods"]:
        if m not in cfgs:
            continue
        diff = config_differences(cfgs[m], cfgs[paper])
        text = "; ".join(f"`{k}` = {json.dumps(v)} (paper: {json.dumps(r)})"
                         for k, v, r in diff) or "none (the paper preset)"
        lines.append(f"- **{m}**: {text}")
    lines.append("")
    return lines


def _md_table1_paper_layout(data, rows) -> list[str]:
    """Table I as the paper lays it out: methods × geometries, cells ADD-S / pos / ori."""
    geoms = data["geometries"]
    by = {(r["geometry"], r["method"]): r for r in rows}
    lines = ["### Table I in the paper's layout (means: ADD-S mm / position mm / orientation °)",
             "", "| method | " + " | ".join(geoms) + " |", "|---|" + "---|" * len(geoms)]
    for m in data["methods"]:
        if not any((g, m) in by for g in geoms):
            continue
        cells = [("–" if (g, m) not in by else
                  f"{_f(by[(g, m)]['add_s_mm_mean'])} / {_f(by[(g, m)]['pos_mm_mean'])} / "
                  f"{_f(by[(g, m)]['ori_deg_mean'], 1)}")
                 for g in geoms]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def _md_table2(data, rows) -> list[str]:
    """Table II-style insertion success k/n per method and geometry, and over all."""
    geoms = data["geometries"]
    lines = ["## Table II-style: insertion success (k/n)", "",
             "| method | " + " | ".join(geoms) + " | all |",
             "|---|" + "---|" * (len(geoms) + 1)]
    by = {(r["geometry"], r["method"]): r for r in rows}
    for m in data["methods"]:
        cells, k_all, n_all, k1_all = [], 0, 0, 0
        for g in geoms:
            r = by.get((g, m))
            if r is None:
                cells.append("–")
            else:
                cells.append(_insert_cell(r))
                k_all += r["insert_success"]
                n_all += r["insert_n"]
                k1_all += r.get("insert_first_success", r["insert_success"])
        if n_all or any(c != "–" for c in cells):
            total = {"insert_success": k_all, "insert_n": n_all, "insert_first_success": k1_all}
            lines.append(f"| {m} | " + " | ".join(cells) + f" | {_insert_cell(total)} |")
    lines += ["", "k/n: inserted within the attempts (``insert.max_attempts``); "
              "(1st k/n): at the first attempt, where the two differ.", ""]
    return lines


def _insert_cell(r: dict) -> str:
    """``k/n`` inserted within the attempts with its Wilson interval (%), and ``(1st k₁/n
    [interval])`` when the first attempt's count differs."""
    k, n = r["insert_success"], r["insert_n"]
    k1 = r.get("insert_first_success", k)
    text = f"{k}/{n}" + _wilson_text(k, n, r.get("insert_ci_lo"), r.get("insert_ci_hi"))
    if k1 != k:
        text += (f" (1st {k1}/{n}"
                 + _wilson_text(k1, n, r.get("insert_first_ci_lo"), r.get("insert_first_ci_hi"))
                 + ")")
    return text


def _wilson_text(k, n, lo, hi) -> str:
    """`` [lo–hi %]`` of a proportion's interval (computed here when not given)."""
    if lo is None or hi is None:
        ci = stats.wilson_interval(k, n)
        if ci is None:
            return ""
        lo, hi = ci
    return f" [{100 * lo:.0f}–{100 * hi:.0f}%]"


def _md_headline(rep, head) -> list[str]:
    """The relative reductions of ``ours`` over each baseline, with their intervals."""
    conf = 100 * head.get("confidence", stats.CONFIDENCE)
    lines = ["## Headline: relative reductions of " + str(rep["ours"]), "",
             "| over | geometries | ADD-S | position | orientation | orientation (sym-aware) |",
             "|---|---|---|---|---|---|"]
    for other, e in head["over"].items():
        if not e:
            lines.append(f"| {other} | – | not in this sweep | | | |")
            continue
        ci = e.get("ci") or {}
        cells = [_pct(e[k]) + _ci_pct(ci.get(k)) for k in ("add_s", "pos", "ori", "ori_sym")]
        lines.append(f"| {other} | {len(e['geometries'])} | " + " | ".join(cells) + " |")
    lines += ["", "(reduction = 1 − mean over geometries of the method's mean / the same for the "
              f"baseline; [{conf:.0f} % paired bootstrap interval over scenarios, the "
              "per-geometry means recomputed in each resample]; the paper reports 35.8% ADD-S "
              "over BCv-SMC and 28.5% over Man-UKF.)", ""]
    return lines


def _ci_pct(ci) -> str:
    return "" if not ci else f" [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"


def _md_paired(rep, head) -> list[str]:
    """``ours`` − each other method on ADD-S, paired per scenario: mean difference, interval,
    Wilcoxon p and the verdict, per geometry and over all."""
    ours, paired = rep["ours"], head.get("paired") or {}
    if not paired:
        return []
    geoms = [g for g in next(iter(paired.values()))["add_s"] if g != "all"]
    lines = [f"## Paired comparisons: {ours} − other, ADD-S (mm), per scenario (geometry, "
             "pose, seed)", "",
             "Cells: mean difference [95 % bootstrap interval], Wilcoxon signed-rank p; "
             f"negative = {ours} lower. A method is called better only where the interval "
             "excludes zero (no correction for the number of comparisons); with few pairs "
             "(n < 20) a bootstrap interval tends to be too narrow, so a claim whose Wilcoxon "
             "p is ≥ 0.05 is marked.", "",
             "| other | " + " | ".join(geoms) + " | all |", "|---|" + "---|" * (len(geoms) + 1)]
    for other, e in paired.items():
        cells = [_paired_text(e["add_s"][g]) for g in [*geoms, "all"]]
        lines.append(f"| {other} | " + " | ".join(cells) + " |")
    lines.append("")
    for other, e in paired.items():
        lines.append(f"- {_claim(ours, other, e['add_s'])}")
    lines.append("")
    return lines


def _paired_text(c: dict) -> str:
    if not c or not c.get("n"):
        return "–"
    ci = c.get("ci")
    p = c.get("p")
    return (f"{_f(c['mean'])} " + ("" if ci is None else f"[{_f(ci[0])}, {_f(ci[1])}]")
            + ("" if p is None else f", p = {p:.2g}") + f" (n = {c['n']})")


def _claim(ours: str, other: str, cmp: dict) -> str:
    """The sentence a paired comparison supports: who is better on which geometries, and
    where there is no significant difference."""
    groups: dict[str, list[str]] = {"ours": [], "other": [], "none": []}
    for g, c in cmp.items():
        if g != "all" and c.get("n"):
            groups[c["verdict"]].append(g)
    parts = []
    weak = [g for g in groups["ours"] + groups["other"] if (cmp[g].get("p") or 1.0) >= 0.05]
    if groups["ours"]:
        parts.append(f"{ours} beats {other} on {', '.join(groups['ours'])}")
    if groups["other"]:
        parts.append(f"{other} beats {ours} on {', '.join(groups['other'])}")
    if groups["none"]:
        parts.append(f"no significant difference on {', '.join(groups['none'])}")
    text = "; ".join(parts or ["no paired scenarios"])
    if weak:
        text += f" (interval only, Wilcoxon p ≥ 0.05 on {', '.join(weak)})"
    overall = {"ours": f"{ours} better", "other": f"{other} better",
               "none": "no significant difference"}[cmp["all"]["verdict"]]
    return f"ADD-S, {ours} vs {other}: {text} (over all geometries: {overall})."


def _md_targets(rep, head) -> list[str]:
    """Each target of the headline with met / not met and its interval."""
    t = head["targets"]
    ours = rep["ours"]
    lines = ["## Targets", ""]
    a = t["add_s_reduction_vs_vision"]
    lines.append(f"- ADD-S reduction of {ours} over {rep['vision_baseline']} ≥ "
                 f"{100 * a['target']:.0f}%: {_met(a['met'])}"
                 + ("" if a["value"] is None else f" ({100 * a['value']:.1f}%"
                    + _ci_pct(a.get("ci")) + ")")
                 + ("" if a.get("met_with_confidence") is None else
                    "; the interval's lower end is "
                    + ("above" if a["met_with_confidence"] else "below") + " the target"))
    for other, b in t["significantly_better_on_add_s_every_geometry"].items():
        if b.get("per_geometry"):
            rest = [g for g, v in b["per_geometry"].items() if v != "ours"]
            extra = (f" (not significantly better on: {', '.join(rest)})" if rest
                     else " (every geometry in the sweep)")
        else:
            extra = f" ({b.get('note', '')})"
        lines.append(f"- {ours} significantly better than {other} on ADD-S (paired interval "
                     f"below zero) on every geometry: {_met(b['met'])}{extra}")
    ins = t["insertion_rate"]
    lines.append(f"- {ours} inserts in ≥ {100 * ins['target']:.0f}% of episodes: "
                 f"{_met(ins['met'])}"
                 + ("" if ins["value"] is None
                    else f" ({ins['k']}/{ins['n']} = {100 * ins['value']:.0f}%"
                    + _wilson_text(ins["k"], ins["n"], *(ins.get("ci") or (None, None)))
                    + ", Wilson)"))
    lines.append("")
    return lines


def _md_probes_to(data, rep) -> list[str]:
    """Mean probes to ADD-S <= the paper's 2 mm (and the report's own threshold if different)
    per geometry and contact method, with how many episodes reached it / never did."""
    thrs = sorted({2.0, float(rep.get("probes_threshold_mm") or 2.0)}, reverse=True)
    lines = ["## Probes to ADD-S ≤ threshold (contact methods; mean over episodes that reached "
             "it; 0 = reached after the vision phase)", "",
             "| geometry | method | "
             + " | ".join(f"≤ {t:g} mm: mean probes (reached/never)" for t in thrs) + " |",
             "|---|---|" + "---|" * len(thrs)]
    for (g, m), rs in _group(data["ok"]).items():
        if all(r["summary"].get("num_probes", 0) == 0 for r in rs):
            continue
        cells = []
        for t in thrs:
            v = [probes_to(r.get("steps") or [], t, scale=1e3) for r in rs]
            reached = [x for x in v if x is not None]
            mean = np.mean(reached) if reached else None
            cells.append(f"{_f(mean, 1)} ({len(reached)}/{len(v) - len(reached)})")
        lines.append(f"| {g} | {m} | " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def _md_modes(data) -> list[str]:
    """Yaw modes (core/modes.py): true-mode recall after vision (the truth's mode holds >= 1 %),
    the heaviest mode's accuracy after vision and at the end (insertion), and the wrong-mode
    rate at the end, per geometry and method; episodes without mode records are not counted."""
    rows = []
    for (g, m), rs in _group(data["ok"]).items():
        vis = [r["summary"]["vision_modes"] for r in rs if r["summary"].get("vision_modes")]
        fin = [r["summary"]["final_modes"] for r in rs if r["summary"].get("final_modes")]
        if not vis:
            continue
        kept = sum(bool(v["kept"]) for v in vis)
        heavy_v = sum(bool(v["heaviest"]) for v in vis)
        heavy_f = sum(bool(v["heaviest"]) for v in fin)
        wrong = _pct((len(fin) - heavy_f) / len(fin)) if fin else "–"
        rows.append(f"| {g} | {m} | {kept}/{len(vis)} | {heavy_v}/{len(vis)} | "
                    f"{heavy_f}/{len(fin)} | {wrong} |")
    if not rows:
        return []
    return ["## Modes (yaw modulo the part's symmetry; docs/decisions.md, 'Exact SMC: mode "
            "diagnostics')", "",
            "| geometry | method | true mode kept after vision | heaviest after vision | "
            "heaviest at the end | wrong mode at the end |",
            "|---|---|---|---|---|---|", *rows, ""]


def _md_wall_time(data) -> list[str]:
    """Mean wall time per episode and per phase [s], per method."""
    lines = ["## Wall time per episode (s, mean)", "",
             "| method | episodes | wall | vision update | select | probe | contact update "
             "| insert |",
             "|---|---|---|---|---|---|---|---|"]
    per_m = defaultdict(list)
    for r in data["ok"]:
        per_m[r["method"]].append(r["summary"])
    for m in data["methods"]:
        ss = per_m.get(m)
        if not ss:
            continue

        def tm(k, ss=ss):
            return _f(np.mean([s.get("timings", {}).get(k, 0.0) for s in ss]), 1)

        lines.append(f"| {m} | {len(ss)} | {_f(np.mean([s['wall_s'] for s in ss]), 1)} | "
                     f"{tm('vision_update_s')} | {tm('select_s')} | {tm('probe_s')} | "
                     f"{tm('contact_update_s')} | {tm('insert_s')} |")
    lines.append("")
    return lines


def _md_failures(data) -> list[str]:
    """Failed episodes per method and geometry, with the first error."""
    if not data["failed"]:
        return []
    lines = ["## Failures", ""]
    for (g, m), rs in _group(data["failed"]).items():
        lines.append(f"- {m} on {g}: {len(rs)} failed; first error: "
                     f"`{rs[0].get('error', '?')[:300]}`")
    lines.append("")
    return lines


def _md_figures(figs) -> list[str]:
    """The figures with their captions."""
    if not figs:
        return []
    lines = ["## Figures", ""]
    for name, caption in figs:
        lines += [f"![{caption}]({name})", "", f"*{caption}*", ""]
    return lines


# ----------------------------------------------------------------------------- entry points
def _write_table1_csv(path: Path, rows: list[dict]) -> None:
    """table1.csv: floats with 6 significant digits, empty cells for missing values."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=TABLE1_COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else (f"{r[k]:.6g}" if isinstance(r[k], float)
                                                     else r[k]))
                        for k in TABLE1_COLUMNS})


#: episodes.csv: (column, summary field, scale) per finished episode
EPISODE_COLUMNS = (("add_s_mm", "add_s_m", 1e3), ("pos_err_mm", "pos_err_m", 1e3),
                   ("rot_err_sym_deg", "rot_err_sym_rad", 180.0 / math.pi),
                   ("vision_add_s_mm", "vision_add_s_m", 1e3), ("inserted", "inserted", None),
                   ("inserted_first_attempt", "inserted_first_attempt", None),
                   ("insert_attempts", "insert_attempts", None),
                   ("probes_used", "probes_used", None), ("stop_reason", "stop_reason", None),
                   ("wall_s", "wall_s", 1.0))


def episode_row(r: dict) -> dict:
    """One episodes.csv row of a finished record: scenario, errors (mm, deg), insertion,
    probes, and the modes (true mode kept after vision, heaviest at the end; empty if unknown)."""
    s = r.get("summary") or {}
    row = {k: r.get(k) for k in ("method", "geometry", "pose_index", "seed")}
    for col, key, scale in EPISODE_COLUMNS:
        v = s.get(key)
        row[col] = (f"{v * scale:.6g}" if scale is not None and isinstance(v, (int, float))
                    and not isinstance(v, bool) else ("" if v is None else v))
    row["vision_true_mode_kept"] = (s.get("vision_modes") or {}).get("kept", "")
    row["final_true_mode_heaviest"] = (s.get("final_modes") or {}).get("heaviest", "")
    return row


def _write_episodes_csv(path: Path, records: list[dict]) -> None:
    """episodes.csv: one row per finished episode (:func:`episode_row`)."""
    rows = [episode_row(r) for r in records]
    cols = ["method", "geometry", "pose_index", "seed"] + [c for c, _, _ in EPISODE_COLUMNS] + [
        "vision_true_mode_kept", "final_true_mode_heaviest"]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)


def write_report(directory: str | Path, figures: bool = True, complete_only: bool = True,
                 holdout: list | tuple = ()) -> Path:
    """Write report.md, table1.csv, episodes.csv, headline.json and the figures; returns
    report.md's path.
    ``holdout``: tuning manifests (files or sweep directories) for the hold-out check, besides
    the sweep config's ``protocol.tuning_manifests``."""
    data = load(directory, complete_only)
    d = data["dir"]
    check = holdout_result(data, holdout)
    rows = table1(data)
    _write_table1_csv(d / "table1.csv", rows)
    _write_episodes_csv(d / "episodes.csv", data["ok"])
    head = headline(rows, data["report"], data)
    head["holdout"] = check
    head["claims"] = to_jsonable(claims.paper_claims(data, head))
    (d / "headline.json").write_text(json.dumps(to_jsonable(head), indent=1))
    figs = []
    if figures:
        from bctoolkit.experiments import plots

        figs = plots.report_figures(data, rows)
    path = d / "report.md"
    path.write_text(_markdown(data, rows, head, figs))
    return path


def tuning_manifest_paths(data: dict, extra: list | tuple = ()) -> list[Path]:
    """The tuning manifests to check against: ``extra`` (``--holdout``), then the sweep's
    ``protocol.tuning_manifests`` (as resolved at sweep time; relative ones against the sweep
    directory; :func:`holdout_result` counts a manifest named twice once)."""
    sw = data["sweep"]
    listed = ((sw.get("resolved") or {}).get("tuning_manifests")
              or ((sw.get("protocol") or {}).get("tuning_manifests")) or [])
    return [*map(Path, extra), *(Path(x) if Path(x).is_absolute() else
                                 Path(os.path.normpath(data["dir"] / x)) for x in listed)]


def table_manifest(data: dict) -> dict:
    """The sweep's own ``manifest.json``; for a sweep run before manifests were written, one
    built from its records (each episode's hole pose)."""
    path = data["dir"] / ho.MANIFEST_FILE
    if path.is_file():
        return ho.read_manifest(path)
    poses = (data["sweep"].get("resolved") or {}).get("table_poses") or []
    return ho.manifest_from_records(data["sweep"].get("name", data["dir"].name),
                                    data["ok"] + data["failed"], poses,
                                    f"{path} (absent: built from results.jsonl)")


def holdout_result(data: dict, extra: list | tuple = ()) -> dict | None:
    """The hold-out check of the sweep against its tuning manifests; None when none is given.
    A missing manifest raises :class:`holdout.HoldoutError` naming it and the fix."""
    paths = tuning_manifest_paths(data, extra)
    if not paths:
        return None
    tuning, seen = [], set()
    for p in paths:  # a manifest named twice, or copied, counts once (the first naming)
        m = ho.read_manifest(p)
        ident = (m.get("sweep"), tuple(sorted(
            str(s.get("hash") or (s.get("geometry"), s["X_WO"], s["seed"]))
            for s in m["scenarios"])))
        if ident not in seen:
            seen.add(ident)
            tuning.append(m)
    return ho.holdout_check(table_manifest(data), tuning)


def write_report_warning_lines(directory, holdout: list | tuple = ()) -> Path:
    """:func:`write_report`, printing each distinct warning it raises as one ``warning: ...``
    line on stderr (e.g. an episode's unreadable ``particles.npz``: its figure is skipped)."""
    import warnings

    import typer

    with warnings.catch_warnings(record=True) as caught:  # the filters in force still apply
        try:
            return write_report(directory, holdout=holdout)
        finally:
            lines = dict.fromkeys(" ".join(str(w.message).split()) for w in caught)
            for line in lines:
                typer.echo(f"warning: {line}", err=True)


HOLDOUT_EXIT_CODE = 3  # `bctoolkit report` / `ablate` when the hold-out check fails


def exit_if_holdout_failed(directory) -> None:
    """After a report: exit with :data:`HOLDOUT_EXIT_CODE` and a message on stderr if its
    hold-out check failed (the report itself is written, with the section flagged)."""
    import typer

    try:
        check = json.loads((Path(directory) / "headline.json").read_text()).get("holdout")
    except (OSError, ValueError):
        return
    if check and not check.get("passed"):
        typer.echo(f"hold-out check FAILED: {check.get('n_overlaps', 0)} table scenarios within "
                   f"{check['pos_tol_mm']:g} mm and {check['yaw_tol_deg']:g}° of a tuning "
                   f"scenario, shared seeds {check['shared_seeds'] or 'none'} (tuning manifests: "
                   f"{', '.join(check['manifests'])}); see the report's 'Protocol' section",
                   err=True)
        raise typer.Exit(HOLDOUT_EXIT_CODE)


def archive(directory) -> Path:
    """Write DIR/results.jsonl.xz: the sweep's records (this sweep's jobs, one per key,
    without error tracebacks), from which the report can be written again."""
    data = load(directory, complete_only=False)
    return write_archive(data["ok"] + data["failed"], Path(directory) / ARCHIVE_FILE)


def cli_report(directory, holdout: list | tuple = (), archive_too: bool = False) -> Path:
    """``bctoolkit report DIR [--holdout PATH ...] [--archive]``; exits 3 if the hold-out
    check fails."""
    import typer

    path = write_report_warning_lines(directory, holdout)
    typer.echo(f"report: {path} (with table1.csv, headline.json and figures in {Path(directory)})")
    if archive_too:
        typer.echo(f"archive: {archive(directory)}")
    exit_if_holdout_failed(directory)
    return path
