"""Reports from a sweep's ``results.jsonl``: the paper's Table I and Table II-style insertion
success, the headline relative improvements, and the figures (Fig. 4, 5, 6-style and the
particle belief over the depth image, drawn by :mod:`bctoolkit.experiments.plots`).

Files written into the sweep directory:

- ``table1.csv``: one row per geometry × method with columns :data:`TABLE1_COLUMNS`
  (converged = after the last measurement; mm and degrees; std is the sample standard
  deviation, ddof = 1, over episodes = poses × seeds; 0 for a single episode);
- ``headline.json``: relative reductions (fractions) of ADD-S, position and orientation error
  of ``ours`` (BC-IG) over the vision baseline (BCv-SMC) and the parametric one (Man-UKF):
  ``1 - mean_g(ours) / mean_g(other)`` with ``mean_g`` the mean over geometries of the
  per-geometry means (as the paper's "average over geometries"), per-geometry ones too, and
  the targets with met / not met;
- ``report.md``; figures ``fig4_convergence.png``, ``fig5_ig_vs_map.png``,
  ``fig6_probes_insertion.png``, ``convergence_mean.png``, ``belief_depth.png``.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml

from bctoolkit.core.errors import ConfigError
from bctoolkit.experiments.store import RESULTS_FILE, latest_by_key, read_records, to_jsonable
from bctoolkit.experiments.summary import probes_to

__all__ = ["TABLE1_COLUMNS", "load", "table1", "headline", "write_report", "cli_report"]

TABLE1_COLUMNS = ("geometry", "method", "n", "add_s_mm_mean", "add_s_mm_std", "pos_mm_mean",
                  "pos_mm_std", "ori_deg_mean", "ori_deg_std", "ori_sym_deg_mean",
                  "ori_sym_deg_std", "insert_success", "insert_n", "insert_first_success")
METRICS = {"add_s": ("add_s_m", 1e3), "pos": ("pos_err_m", 1e3),
           "ori": ("rot_err_rad", 180 / math.pi), "ori_sym": ("rot_err_sym_rad", 180 / math.pi)}
MEAN_COLUMNS = {"add_s": "add_s_mm_mean", "pos": "pos_mm_mean", "ori": "ori_deg_mean",
                "ori_sym": "ori_sym_deg_mean"}
DEFAULT_REPORT = {"ours": "BC-IG", "vision_baseline": "BCv-SMC", "parametric": "Man-UKF",
                  "others": ["GTSAM", "ICP"], "map_variant": "BC-MAP", "example_geometry": None,
                  "insert_target": 0.9, "reduction_target": 0.3, "belief_steps": None,
                  "probes_threshold_mm": 2.0}


# ----------------------------------------------------------------------------- loading
def load(directory: str | Path, complete_only: bool = True) -> dict:
    """Records (latest per key), split into ok / failed, plus the sweep description. With the
    sweep's ``jobs.json``: only this sweep's records, and (``complete_only``) only scenarios
    that every method has finished."""
    d = Path(directory)
    path = d / RESULTS_FILE
    if not path.is_file():
        raise ConfigError(f"{path} does not exist: run `bctoolkit ablate CONFIG --out {d}` first")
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
            "n_incomplete": n_incomplete, "n_jobs": len(jobs) if jobs is not None else None}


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
    """Rows of Table I + insertion success, in geometry then method order."""
    groups = _group(data["ok"])
    rows = []
    for g in data["geometries"]:
        for m in data["methods"]:
            rs = groups.get((g, m), [])
            if not rs:
                continue
            row: dict = {"geometry": g, "method": m, "n": len(rs)}
            for short, col in (("add_s", "add_s_mm"), ("pos", "pos_mm"), ("ori", "ori_deg"),
                               ("ori_sym", "ori_sym_deg")):
                key, scale = METRICS[short]
                mu, sd = _stats([r["summary"].get(key) for r in rs])
                row[col + "_mean"] = None if mu is None else mu * scale
                row[col + "_std"] = None if sd is None else sd * scale
            ins = [r["summary"].get("inserted") for r in rs
                   if r["summary"].get("inserted") is not None]
            row["insert_success"] = int(sum(bool(x) for x in ins))
            row["insert_n"] = len(ins)
            first = [r["summary"].get("inserted_first_attempt", r["summary"].get("inserted"))
                     for r in rs if r["summary"].get("inserted") is not None]
            row["insert_first_success"] = int(sum(bool(x) for x in first))
            rows.append(row)
    return rows


def _mean_of(rows, method, col, geoms):
    vals = [r[col] for r in rows
            if r["method"] == method and r["geometry"] in geoms and r[col] is not None]
    return float(np.mean(vals)) if len(vals) == len(geoms) and vals else None


def headline(rows: list[dict], rep: dict) -> dict:
    """Relative reductions of ``ours`` over the vision-only and parametric baselines, and the
    report's targets (met / not met / not evaluated)."""
    ours = rep["ours"]
    by = {(r["geometry"], r["method"]): r for r in rows}
    out: dict = {"ours": ours, "over": {}, "targets": {}}
    for other in (rep["vision_baseline"], rep["parametric"]):
        out["over"][other] = _reductions(rows, by, ours, other)
    out["targets"] = _targets(rows, by, rep, out["over"])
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


def _targets(rows, by, rep, over) -> dict:
    """ADD-S reduction over the vision baseline, beating the others on ADD-S on every
    geometry, and the insertion rate of ``ours``, each with its target and met / not met."""
    ours = rep["ours"]
    t: dict = {}
    vb = over.get(rep["vision_baseline"])
    t["add_s_reduction_vs_vision"] = {
        "target": rep["reduction_target"], "value": None if not vb else vb["add_s"],
        "met": None if not vb or vb["add_s"] is None
        else bool(vb["add_s"] >= rep["reduction_target"])}
    beats = {}
    for other in [rep["parametric"], *rep["others"]]:
        geoms = [g for (g, m) in by if m == ours and (g, other) in by]
        if not geoms:
            beats[other] = {"met": None, "note": "not in this sweep (or no successful episode)"}
            continue
        per = {g: bool(by[(g, ours)]["add_s_mm_mean"] < by[(g, other)]["add_s_mm_mean"])
               for g in geoms}
        beats[other] = {"met": all(per.values()), "per_geometry": per}
    t["beats_on_add_s_every_geometry"] = beats
    ours_rows = [r for r in rows if r["method"] == ours]
    k = sum(r["insert_success"] for r in ours_rows)
    n = sum(r["insert_n"] for r in ours_rows)
    t["insertion_rate"] = {"target": rep["insert_target"], "value": (k / n) if n else None,
                           "k": k, "n": n,
                           "met": None if not n else bool(k / n >= rep["insert_target"])}
    return t


# ----------------------------------------------------------------------------- markdown
def _f(v, nd=2):
    return "–" if v is None else f"{v:.{nd}f}"


def _pm(row, col, nd=2):
    return f"{_f(row[col + '_mean'], nd)} ± {_f(row[col + '_std'], nd)}"


def _pct(v):
    return "–" if v is None else f"{100 * v:.1f}%"


def _met(met):
    return "not evaluated" if met is None else ("**met**" if met else "**not met**")


def _markdown(data, rows, head, figs) -> str:
    """report.md: overview, protocol, Table I (two layouts), Table II, headline, targets,
    probes to threshold, modes, wall times, failures, figures."""
    rep = data["report"]
    sections = [_md_overview(data), _md_protocol(data), _md_table1(data, rows),
                _md_table1_paper_layout(data, rows), _md_table2(data, rows),
                _md_headline(rep, head), _md_targets(rep, head), _md_probes_to(data, rep),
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


def _md_protocol(data: dict) -> list[str]:
    """The table's and the tuning set's poses and seeds, and whether they are disjoint."""
    sw = data["sweep"]
    res = sw.get("resolved") or {}
    poses = sw.get("poses") or {}
    tun = ((sw.get("protocol") or {}).get("tuning")) or {}
    seeds = sw.get("seeds") or sorted({r["seed"] for r in data["ok"] + data["failed"]})
    lines = ["## Protocol: tuning vs. table", ""]
    if not sw:
        lines += ["No `sweep.yaml` beside the results: the poses and seeds used for tuning are "
                  "not recorded for this directory.", ""]
        return lines
    table_poses = np.asarray(res.get("table_poses") or [], dtype=float).reshape(-1, 3)
    tuning_poses = np.asarray(res.get("tuning_poses") or [], dtype=float).reshape(-1, 3)
    if poses.get("explicit") is not None:
        src = f"{len(table_poses)} poses listed explicitly in the sweep config"
    else:
        src = (f"{len(table_poses)} poses sampled uniformly in the prior bounds from pose seed "
               f"{poses.get('seed')}")
    lines.append(f"- **Table**: {src}; inference seeds {list(seeds)}.")
    lines.append(f"- **Tuning** (reserved; every parameter tuned by hand or search was tuned only "
                 f"on these): {len(tuning_poses)} poses from pose seed {tun.get('pose_seed')}, "
                 f"inference seeds {tun.get('seeds')}."
                 + (f" {tun['note']}" if tun.get("note") else ""))
    same_pose = 0
    if len(table_poses) and len(tuning_poses):
        d = np.abs(table_poses[:, None, :] - tuning_poses[None, :, :]).max(axis=2)
        same_pose = int((d < 1e-9).any(axis=1).sum())
    shared_seeds = sorted(set(seeds) & set(tun.get("seeds") or []))
    ok = same_pose == 0 and not shared_seeds
    lines.append(f"- Disjoint: **{'yes' if ok else 'NO'}** ({same_pose} shared poses, shared "
                 f"seeds {shared_seeds or 'none'}).")
    lines.append("")
    return lines


def _md_table1(data, rows) -> list[str]:
    """Table I, one row per geometry × method (mean ± std), and methods that never ran."""
    lines = ["## Table I: converged pose error (mean ± std over poses × seeds)", "",
             "| geometry | method | n | ADD-S (mm) | pos (mm) | ori (°) | ori sym-aware (°) "
             "| insertion |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['geometry']} | {r['method']} | {r['n']} | {_pm(r, 'add_s_mm')} | "
                     f"{_pm(r, 'pos_mm')} | {_pm(r, 'ori_deg', 1)} | {_pm(r, 'ori_sym_deg', 1)} "
                     f"| {_insert_cell(r)} |")
    done = {(r["geometry"], r["method"]) for r in rows}
    for (g, m), rs in _group(data["failed"]).items():
        if (g, m) not in done:
            error = rs[0].get("error", "?")[:90].replace("|", "/")
            lines.append(f"| {g} | {m} | 0 | not run: {error} | | | | |")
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
    """``k/n`` inserted within the attempts, with ``(1st k₁/n)`` when the first attempt's
    count differs."""
    k, n = r["insert_success"], r["insert_n"]
    k1 = r.get("insert_first_success", k)
    return f"{k}/{n}" if k1 == k else f"{k}/{n} (1st {k1}/{n})"


def _md_headline(rep, head) -> list[str]:
    """The relative reductions of ``ours`` over each baseline."""
    lines = ["## Headline: relative reductions of " + str(rep["ours"]), "",
             "| over | geometries | ADD-S | position | orientation | orientation (sym-aware) |",
             "|---|---|---|---|---|---|"]
    for other, e in head["over"].items():
        if not e:
            lines.append(f"| {other} | – | not in this sweep | | | |")
            continue
        lines.append(f"| {other} | {len(e['geometries'])} | {_pct(e['add_s'])} | "
                     f"{_pct(e['pos'])} | {_pct(e['ori'])} | {_pct(e['ori_sym'])} |")
    lines += ["", "(reduction = 1 − mean over geometries of the method's mean / the same for the "
              "baseline; the paper reports 35.8% ADD-S over BCv-SMC and 28.5% over Man-UKF.)", ""]
    return lines


def _md_targets(rep, head) -> list[str]:
    """Each target of the headline with met / not met."""
    t = head["targets"]
    ours = rep["ours"]
    lines = ["## Targets", ""]
    a = t["add_s_reduction_vs_vision"]
    lines.append(f"- ADD-S reduction of {ours} over {rep['vision_baseline']} ≥ "
                 f"{100 * a['target']:.0f}%: {_met(a['met'])}"
                 + ("" if a["value"] is None else f" ({100 * a['value']:.1f}%)"))
    for other, b in t["beats_on_add_s_every_geometry"].items():
        if b.get("per_geometry"):
            lost = [g for g, ok in b["per_geometry"].items() if not ok]
            extra = f" (worse on: {', '.join(lost)})" if lost else " (every geometry in the sweep)"
        else:
            extra = f" ({b.get('note', '')})"
        lines.append(f"- {ours} beats {other} on ADD-S on every geometry: {_met(b['met'])}{extra}")
    ins = t["insertion_rate"]
    lines.append(f"- {ours} inserts in ≥ {100 * ins['target']:.0f}% of episodes: "
                 f"{_met(ins['met'])}"
                 + ("" if ins["value"] is None
                    else f" ({ins['k']}/{ins['n']} = {100 * ins['value']:.0f}%)"))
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


def write_report(directory: str | Path, figures: bool = True, complete_only: bool = True) -> Path:
    """Write report.md, table1.csv, headline.json and the figures; returns report.md's path."""
    data = load(directory, complete_only)
    d = data["dir"]
    rows = table1(data)
    _write_table1_csv(d / "table1.csv", rows)
    head = headline(rows, data["report"])
    (d / "headline.json").write_text(json.dumps(head, indent=1))
    figs = []
    if figures:
        from bctoolkit.experiments import plots

        figs = plots.report_figures(data, rows)
    path = d / "report.md"
    path.write_text(_markdown(data, rows, head, figs))
    return path


def write_report_warning_lines(directory) -> Path:
    """:func:`write_report`, printing each distinct warning it raises as one ``warning: ...``
    line on stderr (e.g. an episode's unreadable ``particles.npz``: its figure is skipped)."""
    import warnings

    import typer

    with warnings.catch_warnings(record=True) as caught:  # the filters in force still apply
        try:
            return write_report(directory)
        finally:
            lines = dict.fromkeys(" ".join(str(w.message).split()) for w in caught)
            for line in lines:
                typer.echo(f"warning: {line}", err=True)


def cli_report(directory) -> Path:
    """``bctoolkit report DIR``."""
    import typer

    path = write_report_warning_lines(directory)
    typer.echo(f"report: {path} (with table1.csv, headline.json and figures in {Path(directory)})")
    return path
