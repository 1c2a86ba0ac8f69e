"""Reports from a sweep's ``results.jsonl``: the paper's Table I and Table II-style insertion
success, the headline relative improvements, and the figures (Fig. 4, 5, 6-style and the
particle belief over the depth image).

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

__all__ = ["TABLE1_COLUMNS", "load", "table1", "headline", "write_report", "cli_report",
           "episode_figures", "project_to_image"]

TABLE1_COLUMNS = ("geometry", "method", "n", "add_s_mm_mean", "add_s_mm_std", "pos_mm_mean",
                  "pos_mm_std", "ori_deg_mean", "ori_deg_std", "ori_sym_deg_mean",
                  "ori_sym_deg_std", "insert_success", "insert_n")
METRICS = {"add_s": ("add_s_m", 1e3), "pos": ("pos_err_m", 1e3), "ori": ("rot_err_rad", 180 / math.pi),
           "ori_sym": ("rot_err_sym_rad", 180 / math.pi)}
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
    sweep = {}
    if (d / "sweep.yaml").is_file():
        sweep = yaml.safe_load((d / "sweep.yaml").read_text()) or {}
    rep = dict(DEFAULT_REPORT)
    rep.update(sweep.get("report") or {})
    n_other = n_incomplete = 0
    jobs = json.loads((d / "jobs.json").read_text()) if (d / "jobs.json").is_file() else None
    if jobs is not None:
        keep = {j["key"] for j in jobs}
        n_other = sum(1 for r in recs if r["key"] not in keep)
        recs = [r for r in recs if r["key"] in keep]
        if complete_only:
            # a scenario (geometry, pose, seed) counts once every method has a record for it,
            # so that methods are compared on the same scenarios
            have = {r["key"] for r in recs}
            scen = defaultdict(list)
            for j in jobs:
                scen[(j.get("geometry_index", j["geometry"]), j["pose_index"], j["seed"])].append(j["key"])
            done = {k for ks in scen.values() if all(k in have for k in ks) for k in ks}
            n_incomplete = sum(1 for ks in scen.values() if any(k in have for k in ks) and not all(k in have for k in ks))
            recs = [r for r in recs if r["key"] in done]
    methods = list((sweep.get("resolved") or {}).get("methods") or [])
    geoms: list[str] = []
    for r in recs:
        if r.get("method") not in methods:
            methods.append(r.get("method"))
        if r.get("geometry") not in geoms:
            geoms.append(r.get("geometry"))
    return {"dir": d, "ok": [r for r in recs if r.get("status") == "ok"],
            "failed": [r for r in recs if r.get("status") != "ok"], "sweep": sweep, "report": rep,
            "methods": methods, "geometries": geoms, "n_other": n_other, "n_incomplete": n_incomplete,
            "n_jobs": len(jobs) if jobs is not None else None}


def probes_to(rec: dict, thr_mm: float):
    """Contact probes an episode took until its ADD-S first fell to ``thr_mm`` or below
    (0: already after the vision phase); None if never. From the recorded steps."""
    for st in rec.get("steps") or []:
        if st.get("phase") == "prior":
            continue
        v = st.get("add_s_m")
        if v is not None and v * 1e3 <= thr_mm:
            return int(st.get("probe", 0)) if st.get("phase") == "contact" else 0
    return None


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
            ins = [r["summary"].get("inserted") for r in rs if r["summary"].get("inserted") is not None]
            row["insert_success"] = int(sum(bool(x) for x in ins))
            row["insert_n"] = len(ins)
            rows.append(row)
    return rows


def _mean_of(rows, method, col, geoms):
    vals = [r[col] for r in rows if r["method"] == method and r["geometry"] in geoms and r[col] is not None]
    return float(np.mean(vals)) if len(vals) == len(geoms) and vals else None


def headline(rows: list[dict], rep: dict) -> dict:
    """Relative reductions of ``ours`` over the vision-only and parametric baselines, and the
    issue's targets (met / not met / not evaluated)."""
    ours = rep["ours"]
    out: dict = {"ours": ours, "over": {}, "targets": {}}
    by = {(r["geometry"], r["method"]): r for r in rows}
    cols = {"add_s": "add_s_mm_mean", "pos": "pos_mm_mean", "ori": "ori_deg_mean", "ori_sym": "ori_sym_deg_mean"}
    for other in (rep["vision_baseline"], rep["parametric"]):
        geoms = [g for (g, m) in by if m == ours and (g, other) in by]
        if not geoms:
            out["over"][other] = None
            continue
        entry: dict = {"geometries": geoms, "per_geometry": {}}
        for name, col in cols.items():
            a, b = _mean_of(rows, ours, col, geoms), _mean_of(rows, other, col, geoms)
            entry[name] = None if a is None or not b else 1.0 - a / b
        for g in geoms:
            entry["per_geometry"][g] = {
                name: (1.0 - by[(g, ours)][col] / by[(g, other)][col]) if by[(g, other)][col] else None
                for name, col in cols.items()}
        out["over"][other] = entry
    # targets
    t = out["targets"]
    vb = out["over"].get(rep["vision_baseline"])
    t["add_s_reduction_vs_vision"] = {
        "target": rep["reduction_target"], "value": None if not vb else vb["add_s"],
        "met": None if not vb or vb["add_s"] is None else bool(vb["add_s"] >= rep["reduction_target"])}
    beats = {}
    for other in [rep["parametric"], *rep["others"]]:
        geoms = [g for (g, m) in by if m == ours and (g, other) in by]
        if not geoms:
            beats[other] = {"met": None, "note": "not in this sweep (or no successful episode)"}
            continue
        per = {g: bool(by[(g, ours)]["add_s_mm_mean"] < by[(g, other)]["add_s_mm_mean"]) for g in geoms}
        beats[other] = {"met": all(per.values()), "per_geometry": per}
    t["beats_on_add_s_every_geometry"] = beats
    ours_rows = [r for r in rows if r["method"] == ours]
    k = sum(r["insert_success"] for r in ours_rows)
    n = sum(r["insert_n"] for r in ours_rows)
    t["insertion_rate"] = {"target": rep["insert_target"], "value": (k / n) if n else None,
                           "k": k, "n": n, "met": None if not n else bool(k / n >= rep["insert_target"])}
    return to_jsonable(out)


# ----------------------------------------------------------------------------- markdown
def _f(v, nd=2):
    return "–" if v is None else f"{v:.{nd}f}"


def _pm(row, col, nd=2):
    return f"{_f(row[col + '_mean'], nd)} ± {_f(row[col + '_std'], nd)}"


def _protocol_text(data: dict) -> list[str]:
    sw = data["sweep"]
    res = sw.get("resolved") or {}
    poses = sw.get("poses") or {}
    tun = ((sw.get("protocol") or {}).get("tuning")) or {}
    seeds = sw.get("seeds") or sorted({r["seed"] for r in data["ok"] + data["failed"]})
    lines = ["## Protocol: tuning vs. table", ""]
    if not sw:
        lines += ["No `sweep.yaml` beside the results: the poses and seeds used for tuning are not "
                  "recorded for this directory.", ""]
        return lines
    tp = np.asarray(res.get("table_poses") or [], dtype=float).reshape(-1, 3)
    up = np.asarray(res.get("tuning_poses") or [], dtype=float).reshape(-1, 3)
    if poses.get("explicit") is not None:
        src = f"{len(tp)} poses listed explicitly in the sweep config"
    else:
        src = f"{len(tp)} poses sampled uniformly in the prior bounds from pose seed {poses.get('seed')}"
    lines.append(f"- **Table**: {src}; inference seeds {list(seeds)}.")
    lines.append(f"- **Tuning** (reserved; every parameter tuned by hand or search was tuned only "
                 f"on these): {len(up)} poses from pose seed {tun.get('pose_seed')}, inference seeds "
                 f"{tun.get('seeds')}." + (f" {tun['note']}" if tun.get("note") else ""))
    same_pose = 0
    if len(tp) and len(up):
        d = np.abs(tp[:, None, :] - up[None, :, :]).max(axis=2)
        same_pose = int((d < 1e-9).any(axis=1).sum())
    shared_seeds = sorted(set(seeds) & set(tun.get("seeds") or []))
    ok = same_pose == 0 and not shared_seeds
    lines.append(f"- Disjoint: **{'yes' if ok else 'NO'}** ({same_pose} shared poses, shared seeds "
                 f"{shared_seeds or 'none'}).")
    lines.append("")
    return lines


def _markdown(data, rows, head, figs) -> str:
    rep = data["report"]
    sw = data["sweep"]
    L = [f"# Report: {sw.get('name', data['dir'].name)}", ""]
    n_ok, n_fail = len(data["ok"]), len(data["failed"])
    L += [f"{n_ok} episodes succeeded, {n_fail} failed"
          + (f" (of {data['n_jobs']} in the sweep)" if data.get("n_jobs") else "")
          + f"; methods {', '.join(map(str, data['methods']))}; "
          f"geometries {', '.join(map(str, data['geometries']))}."
          + (f" {data['n_other']} records of other sweep configurations in the same results file are not counted."
             if data.get("n_other") else "")
          + (f" {data['n_incomplete']} scenarios (geometry, pose, seed) that not every method has finished yet are "
             f"left out, so that all methods are compared on the same scenarios." if data.get("n_incomplete") else ""), ""]
    codes = defaultdict(int)
    for r in data["ok"] + data["failed"]:
        codes[r.get("code", "unknown")] += 1
    if codes:
        L += ["Code: " + ", ".join(f"`{c}` ({n} episodes)" for c, n in sorted(codes.items(), key=lambda kv: -kv[1]))
              + " (git commit of bctoolkit each episode ran on; `-dirty`: with uncommitted changes).", ""]
    if sw:
        ep = (sw.get("episode") or {})
        L += [f"Budgets (sweep overrides of the base episode): `{json.dumps(ep)}`.", ""]
    L += _protocol_text(data)
    # Table I
    L += ["## Table I: converged pose error (mean ± std over poses × seeds)", "",
          "| geometry | method | n | ADD-S (mm) | pos (mm) | ori (°) | ori sym-aware (°) | insertion |",
          "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        L.append(f"| {r['geometry']} | {r['method']} | {r['n']} | {_pm(r, 'add_s_mm')} | {_pm(r, 'pos_mm')} | "
                 f"{_pm(r, 'ori_deg', 1)} | {_pm(r, 'ori_sym_deg', 1)} | {r['insert_success']}/{r['insert_n']} |")
    done = {(r["geometry"], r["method"]) for r in rows}
    fails = _group(data["failed"])
    for (g, m), rs in fails.items():
        if (g, m) not in done:
            L.append(f"| {g} | {m} | 0 | not run: {rs[0].get('error', '?')[:90].replace('|', '/')} | | | | |")
    L.append("")
    # the paper's layout: methods × geometries, cells ADD-S / pos / ori (means)
    geoms_ = data["geometries"]
    by_ = {(r["geometry"], r["method"]): r for r in rows}
    L += ["### Table I in the paper's layout (means: ADD-S mm / position mm / orientation °)", "",
          "| method | " + " | ".join(geoms_) + " |", "|---|" + "---|" * len(geoms_)]
    for m in data["methods"]:
        if not any((g, m) in by_ for g in geoms_):
            continue
        cells = [("–" if (g, m) not in by_ else
                  f"{_f(by_[(g, m)]['add_s_mm_mean'])} / {_f(by_[(g, m)]['pos_mm_mean'])} / {_f(by_[(g, m)]['ori_deg_mean'], 1)}")
                 for g in geoms_]
        L.append(f"| {m} | " + " | ".join(cells) + " |")
    L.append("")
    # Table II
    L += ["## Table II-style: insertion success (k/n)", ""]
    geoms = data["geometries"]
    L.append("| method | " + " | ".join(geoms) + " | all |")
    L.append("|---|" + "---|" * (len(geoms) + 1))
    by = {(r["geometry"], r["method"]): r for r in rows}
    for m in data["methods"]:
        cells, K, N = [], 0, 0
        for g in geoms:
            r = by.get((g, m))
            if r is None:
                cells.append("–")
            else:
                cells.append(f"{r['insert_success']}/{r['insert_n']}")
                K += r["insert_success"]
                N += r["insert_n"]
        if N or any(c != "–" for c in cells):
            L.append(f"| {m} | " + " | ".join(cells) + f" | {K}/{N} |")
    L.append("")
    # headline
    L += ["## Headline: relative reductions of " + str(rep["ours"]), ""]
    L += ["| over | geometries | ADD-S | position | orientation | orientation (sym-aware) |", "|---|---|---|---|---|---|"]
    for other, e in head["over"].items():
        if not e:
            L.append(f"| {other} | – | not in this sweep | | | |")
            continue
        pc = lambda v: "–" if v is None else f"{100 * v:.1f}%"  # noqa: E731
        L.append(f"| {other} | {len(e['geometries'])} | {pc(e['add_s'])} | {pc(e['pos'])} | {pc(e['ori'])} | {pc(e['ori_sym'])} |")
    L += ["", "(reduction = 1 − mean over geometries of the method's mean / the same for the "
          "baseline; the paper reports 35.8% ADD-S over BCv-SMC and 28.5% over Man-UKF.)", ""]
    # targets
    t = head["targets"]
    word = lambda met: "not evaluated" if met is None else ("**met**" if met else "**not met**")  # noqa: E731
    L += ["## Targets", ""]
    a = t["add_s_reduction_vs_vision"]
    L.append(f"- ADD-S reduction of {rep['ours']} over {rep['vision_baseline']} ≥ {100 * a['target']:.0f}%: "
             f"{word(a['met'])}" + ("" if a["value"] is None else f" ({100 * a['value']:.1f}%)"))
    for other, b in t["beats_on_add_s_every_geometry"].items():
        extra = ""
        if b.get("per_geometry"):
            lost = [g for g, ok in b["per_geometry"].items() if not ok]
            extra = f" (worse on: {', '.join(lost)})" if lost else " (every geometry in the sweep)"
        else:
            extra = f" ({b.get('note', '')})"
        L.append(f"- {rep['ours']} beats {other} on ADD-S on every geometry: {word(b['met'])}{extra}")
    ins = t["insertion_rate"]
    L.append(f"- {rep['ours']} inserts in ≥ {100 * ins['target']:.0f}% of episodes: {word(ins['met'])}"
             + ("" if ins["value"] is None else f" ({ins['k']}/{ins['n']} = {100 * ins['value']:.0f}%)"))
    L.append("")
    # probes to an ADD-S threshold (the paper's 2 mm, and the report's own if different)
    thrs = sorted({2.0, float(rep.get("probes_threshold_mm") or 2.0)}, reverse=True)
    L += ["## Probes to ADD-S ≤ threshold (contact methods; mean over episodes that reached it; "
          "0 = reached after the vision phase)", "",
          "| geometry | method | " + " | ".join(f"≤ {t:g} mm: mean probes (reached/never)" for t in thrs) + " |",
          "|---|---|" + "---|" * len(thrs)]
    for (g, m), rs in _group(data["ok"]).items():
        if all(r["summary"].get("num_probes", 0) == 0 for r in rs):
            continue
        cells = []
        for t in thrs:
            v = [probes_to(r, t) for r in rs]
            reached = [x for x in v if x is not None]
            cells.append(f"{_f(np.mean(reached) if reached else None, 1)} ({len(reached)}/{len(v) - len(reached)})")
        L.append(f"| {g} | {m} | " + " | ".join(cells) + " |")
    L.append("")
    # timing
    L += ["## Wall time per episode (s, mean)", "", "| method | episodes | wall | vision update | select | probe | contact update | insert |",
          "|---|---|---|---|---|---|---|---|"]
    per_m = defaultdict(list)
    for r in data["ok"]:
        per_m[r["method"]].append(r["summary"])
    for m in data["methods"]:
        ss = per_m.get(m)
        if not ss:
            continue
        tm = lambda k, ss=ss: _f(np.mean([s.get("timings", {}).get(k, 0.0) for s in ss]), 1)  # noqa: E731
        L.append(f"| {m} | {len(ss)} | {_f(np.mean([s['wall_s'] for s in ss]), 1)} | {tm('vision_update_s')} | "
                 f"{tm('select_s')} | {tm('probe_s')} | {tm('contact_update_s')} | {tm('insert_s')} |")
    L.append("")
    if data["failed"]:
        L += ["## Failures", ""]
        for (g, m), rs in _group(data["failed"]).items():
            L.append(f"- {m} on {g}: {len(rs)} failed; first error: `{rs[0].get('error', '?')[:300]}`")
        L.append("")
    if figs:
        L += ["## Figures", ""]
        for name, caption in figs:
            L += [f"![{caption}]({name})", "", f"*{caption}*", ""]
    return "\n".join(L)


# ----------------------------------------------------------------------------- figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _load_particles(rec) -> dict | None:
    d = rec.get("episode_dir")
    if not d:
        return None
    p = Path(d) / "particles.npz"
    if not p.is_file():
        return None
    with np.load(p) as z:
        out = {k: z[k] for k in z.files}
    _rescore_particles(out, Path(d))
    return out


def _rescore_particles(parts: dict, episode_dir: Path) -> None:
    """Recompute the per-particle errors with the episode's own model points (the ones its
    estimate was scored with: same geometry, same metrics stream), so particles and estimate
    share one ADD-S sampling floor (older runs scored particles on a coarser subset)."""
    cfg_path = episode_dir / "resolved_config.yaml"
    if "particles_poses" not in parts or not cfg_path.is_file():
        return
    try:
        from bctoolkit.core.config import EpisodeConfig, build, validate
        from bctoolkit.experiments.episode import Scorer, seed_streams

        cfg = validate(EpisodeConfig, yaml.safe_load(cfg_path.read_text()))
        g = build("geometry", cfg.scenario.geometry)
        sc = Scorer(g, g.block_height, seed_streams(cfg.seed)["metrics"])
        P, gt = parts["particles_poses"], parts["gt"]
        for i in range(P.shape[0]):
            ok = np.all(np.isfinite(P[i]), axis=1)
            if ok.any():
                e = sc.errors(P[i][ok], gt)
                for k, v in e.items():
                    parts["particles_" + k][i, ok] = v
    except Exception:  # noqa: BLE001 - keep the stored errors
        return


def _curve(steps, key, scale):
    return np.array([s["index"] for s in steps]), np.array(
        [np.nan if s.get(key) is None else s[key] * scale for s in steps])


def plot_convergence(axes, steps, particles=None, label=None, color=None, show_particles=True):
    """Rows ADD-S [mm], position [mm], orientation [deg] over measurement index, with the
    top-K particles' errors as a weight-shaded scatter (paper Fig. 4)."""
    rows = (("add_s_m", 1e3, "ADD-S (mm)"), ("pos_err_m", 1e3, "position (mm)"),
            ("rot_err_rad", 180 / math.pi, "orientation (°)"))
    n_vis = max([s["index"] for s in steps if s["phase"] in ("prior", "vision")] or [0])
    for ax, (key, scale, ylab) in zip(axes, rows):
        if show_particles and particles is not None and ("particles_" + key) in particles:
            P = particles["particles_" + key] * scale
            W = particles["particles_w"]
            S, K = P.shape
            x = np.repeat(np.arange(S)[:, None], K, axis=1)
            ok = np.isfinite(P) & np.isfinite(W)
            if ok.any():
                w = W[ok] / np.nanmax(W[ok]) if np.nanmax(W[ok]) > 0 else W[ok]
                ax.scatter(x[ok] + np.random.default_rng(0).uniform(-0.15, 0.15, ok.sum()), P[ok], s=6,
                           c=w, cmap="Greys", vmin=-0.2, vmax=1.0, alpha=0.6, linewidths=0)
        i, y = _curve(steps, key, scale)
        ax.plot(i, y, "-o", ms=3, lw=1.5, label=label, color=color)
        ax.axvline(n_vis + 0.5, color="0.6", ls=":", lw=1)
        ax.set_ylabel(ylab)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("measurement index (vision | contact)")


def project_to_image(points_W, K, X_WC):
    """(M, 3) world points -> (M, 2) pixel coordinates (u, v) and (M,) camera depth."""
    X_CW = np.linalg.inv(np.asarray(X_WC))
    P = np.c_[np.asarray(points_W, float), np.ones(len(points_W))] @ X_CW.T
    z = P[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * P[:, 0] / z + K[0, 2]
        v = K[1, 1] * P[:, 1] / z + K[1, 2]
    return np.c_[u, v], z


def plot_belief_depth(fig, particles, title="", steps=None):
    """The particle belief over the depth image: positions of the top-K particles projected at
    the block-top height, shaded by weight; at measurement indices ``steps`` (default: after
    the vision phase and the last step; negative indices count from the end)."""
    depth = particles.get("vision_depth")
    if depth is None or depth.ndim != 2:
        return False
    K = particles["vision_K"]
    X_WC = particles["vision_X_WC"]
    hz = float(particles["vision_hole_z"])
    step_v = int(particles["vision_step"])
    poses = particles.get("particles_poses")
    W = particles.get("particles_w")
    gt = particles["gt"]
    S = poses.shape[0] if poses is not None else step_v + 1
    if steps:
        idx = sorted({(int(k) % S) for k in steps})
        steps = [(("after vision " if k == step_v else "") + f"(step {k})", k) for k in idx]
    else:
        steps = [(f"after vision (step {step_v})", step_v)]
        if S - 1 != step_v:
            steps.append((f"final (step {S - 1})", S - 1))
    axs = fig.subplots(1, len(steps), squeeze=False)[0]
    valid = particles.get("vision_valid")
    img = np.where(valid, depth, np.nan) if valid is not None else depth
    for ax, (name, s) in zip(axs, steps):
        ax.imshow(img, cmap="viridis")
        if poses is not None:
            p = poses[s]
            w = W[s]
            ok = np.all(np.isfinite(p), axis=1) & np.isfinite(w)
            uv, z = project_to_image(np.c_[p[ok, :2], np.full(ok.sum(), hz)], K, X_WC)
            ww = w[ok] / w[ok].max() if ok.any() and w[ok].max() > 0 else w[ok]
            # heading arrows (3 mm) coloured by yaw: orientation modes show as colours
            tip = np.c_[p[ok, :2] + 0.003 * np.c_[np.cos(p[ok, 2]), np.sin(p[ok, 2])], np.full(ok.sum(), hz)]
            uv2, _ = project_to_image(tip, K, X_WC)
            sc = ax.scatter(uv[:, 0], uv[:, 1], s=6 + 30 * ww, c=np.degrees(p[ok, 2]), cmap="twilight",
                            vmin=-180, vmax=180, alpha=0.9, linewidths=0.3, edgecolors="k")
            ax.quiver(uv[:, 0], uv[:, 1], uv2[:, 0] - uv[:, 0], uv2[:, 1] - uv[:, 1], np.degrees(p[ok, 2]),
                      cmap="twilight", clim=(-180, 180), angles="xy", scale_units="xy", scale=1, width=0.004)
        g_uv, _ = project_to_image(np.array([[gt[0], gt[1], hz]]), K, X_WC)
        g_tip, _ = project_to_image(np.array([[gt[0] + 0.003 * np.cos(gt[2]), gt[1] + 0.003 * np.sin(gt[2]), hz]]), K, X_WC)
        ax.annotate("", xy=g_tip[0], xytext=g_uv[0], arrowprops={"arrowstyle": "->", "color": "r", "lw": 2})
        ax.plot(g_uv[0, 0], g_uv[0, 1], "r+", ms=12, mew=2, label="ground truth (arrow: yaw)")
        ax.set_title(name, fontsize=9)
        # zoom on the belief (with the truth), at least 24 px wide, inside the image
        pts = np.vstack([uv, g_uv]) if poses is not None else g_uv
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        c = 0.5 * (pts.min(0) + pts.max(0))
        half = max(12.0, 0.5 * float(np.max(pts.max(0) - pts.min(0))) + 6.0)
        ax.set_xlim(max(-0.5, c[0] - half), min(depth.shape[1] - 0.5, c[0] + half))
        ax.set_ylim(min(depth.shape[0] - 0.5, c[1] + half), max(-0.5, c[1] - half))
        ax.legend(loc="lower right", fontsize=7)
    if poses is not None:
        fig.colorbar(sc, ax=list(axs), shrink=0.8, label="particle yaw (°); size: weight")
    fig.suptitle(title or "particle belief over the depth image", fontsize=10)
    return True


def episode_figures(out_dir, steps, particles, title=""):
    """Per-episode figures: convergence (Fig. 4-style) and belief over the depth image."""
    plt = _plt()
    out = Path(out_dir)
    fig, axes = plt.subplots(3, 1, figsize=(6, 7), sharex=True)
    plot_convergence(axes, steps, particles)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=110)
    plt.close(fig)
    if particles and particles.get("vision_depth") is not None:
        fig = plt.figure(figsize=(8, 4))
        if plot_belief_depth(fig, particles, title):
            fig.savefig(out / "belief_depth.png", dpi=110)
        plt.close(fig)


def _example(data, method, geometry=None):
    """The example scenario: ``method`` on ``geometry`` (first one otherwise), lowest pose and
    seed, preferring an episode that kept its particles."""
    cands = [r for r in data["ok"] if r["method"] == method and (geometry is None or r["geometry"] == geometry)]
    if not cands:
        return None
    cands.sort(key=lambda r: (_load_particles(r) is None, data["geometries"].index(r["geometry"]),
                              r.get("pose_index", 0), r.get("seed", 0)))
    return cands[0]


def _figures(data, rows) -> list[tuple[str, str]]:
    plt = _plt()
    d = data["dir"]
    rep = data["report"]
    made = []
    geo = rep.get("example_geometry")
    if geo not in data["geometries"]:
        geo = None
    ours = rep["ours"] if any(r["method"] == rep["ours"] for r in data["ok"]) else (data["methods"] or [None])[0]
    ex = _example(data, ours, geo) if ours else None
    # Fig. 4: convergence for an example scenario
    if ex is not None:
        parts = _load_particles(ex)
        fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
        plot_convergence(axes, ex["steps"], parts, label=ex["method"])
        fig.suptitle(f"{ex['method']} on {ex['geometry']} (pose {ex['pose_index']}, seed {ex['seed']}): "
                     f"estimate (line) and top particles (dots, darker = heavier)", fontsize=9)
        fig.tight_layout()
        fig.savefig(d / "fig4_convergence.png", dpi=120)
        plt.close(fig)
        made.append(("fig4_convergence.png", f"Fig. 4-style pose convergence, {ex['method']} on {ex['geometry']}"))
        if parts is not None and parts.get("vision_depth") is not None:
            fig = plt.figure(figsize=(9, 4.2))
            if plot_belief_depth(fig, parts, f"{ex['method']} on {ex['geometry']}: particle belief over the depth image",
                                 steps=rep.get("belief_steps")):
                fig.savefig(d / "belief_depth.png", dpi=120)
                made.append(("belief_depth.png", "Particle belief (top particles, heading ticks) over the last vision-phase depth image"))
            plt.close(fig)
        # Fig. 5: IG vs MAP on the same scenario
        mp = [r for r in data["ok"] if r["method"] == rep["map_variant"] and r["geometry"] == ex["geometry"]
              and r.get("pose_index") == ex.get("pose_index") and r.get("seed") == ex.get("seed")]
        if mp:
            fig, axes = plt.subplots(3, 2, figsize=(10, 7.5), sharex=True, sharey="row")
            plot_convergence(axes[:, 0], ex["steps"], parts, label=ex["method"], color="C0")
            plot_convergence(axes[:, 1], mp[0]["steps"], _load_particles(mp[0]), label=mp[0]["method"], color="C3")
            axes[0, 0].set_title(ex["method"], fontsize=10)
            axes[0, 1].set_title(mp[0]["method"], fontsize=10)
            fig.suptitle(f"{ex['method']} vs {mp[0]['method']} from the same vision belief "
                         f"({ex['geometry']}, pose {ex['pose_index']}, seed {ex['seed']})", fontsize=9)
            fig.tight_layout()
            fig.savefig(d / "fig5_ig_vs_map.png", dpi=120)
            plt.close(fig)
            made.append(("fig5_ig_vs_map.png", f"Fig. 5-style {ex['method']} vs {mp[0]['method']} on one scenario"))
    # mean convergence per method
    if data["ok"]:
        geoms = data["geometries"]
        fig, axes = plt.subplots(3, len(geoms), figsize=(4 * len(geoms), 7.5), sharex=True, squeeze=False)
        for gi, g in enumerate(geoms):
            for mi, m in enumerate(data["methods"]):
                rs = [r for r in data["ok"] if r["method"] == m and r["geometry"] == g and r.get("steps")]
                if not rs:
                    continue
                S = max(len(r["steps"]) for r in rs)
                for ri, (key, scale) in enumerate((("add_s_m", 1e3), ("pos_err_m", 1e3), ("rot_err_sym_rad", 180 / math.pi))):
                    A = np.full((len(rs), S), np.nan)
                    for j, r in enumerate(rs):
                        _, y = _curve(r["steps"], key, scale)
                        A[j, : len(y)] = y
                    mu = np.nanmean(A, axis=0)
                    sd = np.nanstd(A, axis=0)
                    x = np.arange(S)
                    ax = axes[ri, gi]
                    ax.plot(x, mu, "-", color=f"C{mi}", label=m)
                    ax.fill_between(x, mu - sd, mu + sd, color=f"C{mi}", alpha=0.12)
            axes[0, gi].set_title(g, fontsize=10)
            for ri, lab in enumerate(("ADD-S (mm)", "position (mm)", "orientation, sym-aware (°)")):
                axes[ri, gi].grid(alpha=0.3)
                if gi == 0:
                    axes[ri, gi].set_ylabel(lab)
            axes[-1, gi].set_xlabel("measurement index")
        axes[0, 0].legend(fontsize=7)
        fig.suptitle("mean ± std over poses × seeds", fontsize=9)
        fig.tight_layout()
        fig.savefig(d / "convergence_mean.png", dpi=110)
        plt.close(fig)
        made.append(("convergence_mean.png", "Mean convergence over measurement index per geometry and method (± std band)"))
    # Fig. 6: probes to ADD-S <= 2 mm and insertion successes
    contact_methods = [m for m in data["methods"]
                       if any(r["method"] == m and r["summary"].get("num_probes", 0) > 0 for r in data["ok"])]
    ins_methods = [m for m in data["methods"] if any(r["method"] == m for r in rows)]
    if data["ok"] and ins_methods:
        thr = float(rep.get("probes_threshold_mm") or 2.0)
        geoms = data["geometries"]
        fig, axes = plt.subplots(2, 1, figsize=(min(14.0, max(7.0, 2.4 * len(geoms))), 6.5))
        x = np.arange(len(geoms))
        wd = 0.8 / max(1, len(contact_methods))
        for mi, m in enumerate(contact_methods):
            vals, nev = [], []
            for g in geoms:
                v = [probes_to(r, thr) for r in data["ok"] if r["method"] == m and r["geometry"] == g]
                reached = [t for t in v if t is not None]
                vals.append(np.mean(reached) if reached else np.nan)
                nev.append(len(v) - len(reached))
            bars = axes[0].bar(x + (mi - (len(contact_methods) - 1) / 2) * wd, vals, wd, label=m,
                               color=f"C{data['methods'].index(m)}")
            for b, ne in zip(bars, nev):
                if ne:
                    axes[0].annotate(f"{ne}✗", (b.get_x() + b.get_width() / 2, 0), ha="center", va="bottom", fontsize=7)
        top = max([r["summary"].get("num_probes", 0) for r in data["ok"]] or [1])
        axes[0].set_ylim(0, max(1, top) + 0.5)
        axes[0].set_ylabel(f"probes to ADD-S ≤ {thr:g} mm")
        axes[0].set_xticks(x, geoms)
        axes[0].legend(fontsize=7)
        axes[0].grid(alpha=0.3, axis="y")
        wd = 0.8 / max(1, len(ins_methods))
        by = {(r["geometry"], r["method"]): r for r in rows}
        for mi, m in enumerate(ins_methods):
            k = [by[(g, m)]["insert_success"] if (g, m) in by else np.nan for g in geoms]
            axes[1].bar(x + (mi - (len(ins_methods) - 1) / 2) * wd, k, wd, label=m, color=f"C{data['methods'].index(m)}")
        nmax = max([r["insert_n"] for r in rows] or [1])
        axes[1].axhline(nmax, color="0.5", ls=":", lw=1)
        axes[1].set_ylabel(f"successful insertions (of {nmax})")
        axes[1].set_xticks(x, geoms)
        axes[1].legend(fontsize=7)
        axes[1].grid(alpha=0.3, axis="y")
        fig.tight_layout()
        fig.savefig(d / "fig6_probes_insertion.png", dpi=120)
        plt.close(fig)
        made.append(("fig6_probes_insertion.png", f"Fig. 6-style probes to ADD-S ≤ {thr:g} mm (✗: episodes that never reached it) and insertion successes"))
    return made


# ----------------------------------------------------------------------------- entry points
def write_report(directory: str | Path, figures: bool = True, complete_only: bool = True) -> Path:
    """Write report.md, table1.csv, headline.json and the figures; returns report.md's path."""
    data = load(directory, complete_only)
    d = data["dir"]
    rows = table1(data)
    with open(d / "table1.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=TABLE1_COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k]))
                        for k in TABLE1_COLUMNS})
    head = headline(rows, data["report"])
    (d / "headline.json").write_text(json.dumps(head, indent=1))
    figs = _figures(data, rows) if figures else []
    path = d / "report.md"
    path.write_text(_markdown(data, rows, head, figs))
    return path


def cli_report(directory) -> Path:
    """``bctoolkit report DIR``."""
    import typer

    path = write_report(directory)
    typer.echo(f"report: {path} (with table1.csv, headline.json and figures in {Path(directory)})")
    return path


