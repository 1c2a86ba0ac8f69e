"""Figures of an episode and of a sweep's report (matplotlib, Agg backend).

- per episode: ``convergence.png`` (Fig. 4-style) and ``belief_depth.png`` (the particle
  belief over the last vision-phase depth image), :func:`episode_figures`;
- per sweep: ``fig4_convergence.png``, ``belief_depth.png``, ``fig5_ig_vs_map.png``,
  ``convergence_mean.png`` and ``fig6_probes_insertion.png``, :func:`report_figures`.

Every mean drawn carries its 95 % interval (bootstrap over episodes; Wilson for insertion
rates), and every legend sits outside the axes (:func:`legend_outside`), where it covers no
data.
"""

from __future__ import annotations

import math
import warnings
import zipfile
import zlib
from pathlib import Path

import numpy as np
import yaml

from bctoolkit.experiments import stats
from bctoolkit.experiments.summary import Scorer, probes_to, seed_streams

__all__ = ["episode_figures", "report_figures", "plot_convergence", "plot_belief_depth",
           "project_to_image", "load_particles", "UnreadableParticlesWarning", "legend_outside"]

ERROR_ROWS = (("add_s_m", 1e3, "ADD-S (mm)"), ("pos_err_m", 1e3, "position (mm)"),
              ("rot_err_rad", 180 / math.pi, "orientation (°)"))
MEAN_ROWS = (("add_s_m", 1e3, "ADD-S (mm)"), ("pos_err_m", 1e3, "position (mm)"),
             ("rot_err_sym_rad", 180 / math.pi, "orientation, sym-aware (°)"))
HEADING_M = 0.003  # length of the heading arrows in the belief figure [m]


class UnreadableParticlesWarning(UserWarning):
    """An episode's ``particles.npz`` cannot be read; its figures are drawn without it."""


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def legend_outside(ax, fontsize: int = 7, below: bool = False):
    """The axes' legend outside it: to the right of the axes (``below``: under it), anchored
    to its edge, so that it covers no data; None if nothing is labelled."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return None
    if below:
        return ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.08),
                         fontsize=fontsize, ncol=min(3, len(labels)), frameon=False)
    return ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                     fontsize=fontsize, borderaxespad=0.0)


# ----------------------------------------------------------------------------- particles
def load_particles(rec: dict) -> dict | None:
    """The ``particles.npz`` of a sweep record's episode directory, rescored; None if absent or
    unreadable (truncated, not a zip: warned with :class:`UnreadableParticlesWarning`)."""
    d = rec.get("episode_dir")
    if not d:
        return None
    p = Path(d) / "particles.npz"
    if not p.is_file():
        return None
    try:
        with open(p, "rb") as fh:
            z = np.load(fh, allow_pickle=False)
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise ValueError("not an .npz archive")
            with z:
                out = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as e:
        warnings.warn(f"{p} is unreadable ({type(e).__name__}: {e}); the report draws that "
                      f"episode without its particles (rerun the episode to restore them)",
                      UnreadableParticlesWarning, stacklevel=2)
        return None
    _rescore_particles(out, Path(d))
    return out


def _rescore_particles(parts: dict, episode_dir: Path) -> None:
    """Recompute the per-particle errors with the episode's own model points (the ones its
    estimate was scored with: same geometry, same metrics stream), so particles and estimate
    share one ADD-S sampling floor whatever subset the particles were scored on."""
    cfg_path = episode_dir / "resolved_config.yaml"
    if "particles_poses" not in parts or not cfg_path.is_file():
        return
    try:
        from bctoolkit.core.config import EpisodeConfig, build, validate

        cfg = validate(EpisodeConfig, yaml.safe_load(cfg_path.read_text()))
        geometry = build("geometry", cfg.scenario.geometry)
        scorer = Scorer(geometry, geometry.block_height, seed_streams(cfg.seed)["metrics"])
        poses, true_pose = parts["particles_poses"], parts["gt"]
        for i in range(poses.shape[0]):
            ok = np.all(np.isfinite(poses[i]), axis=1)
            if ok.any():
                for k, v in scorer.errors(poses[i][ok], true_pose).items():
                    parts["particles_" + k][i, ok] = v
    except Exception:  # noqa: BLE001 - keep the stored errors
        return


# ----------------------------------------------------------------------------- convergence
def _curve(steps, key, scale):
    """(measurement indices, ``key`` × ``scale`` per step, NaN where missing)."""
    return np.array([s["index"] for s in steps]), np.array(
        [np.nan if s.get(key) is None else s[key] * scale for s in steps])


def _particle_scatter(ax, particles, key, scale) -> None:
    """The top-K particles' errors per step, shaded by weight (darker = heavier)."""
    errors = particles["particles_" + key] * scale
    w_all = particles["particles_w"]
    n_steps, k = errors.shape
    x = np.repeat(np.arange(n_steps)[:, None], k, axis=1)
    ok = np.isfinite(errors) & np.isfinite(w_all)
    if ok.any():
        w = w_all[ok] / np.nanmax(w_all[ok]) if np.nanmax(w_all[ok]) > 0 else w_all[ok]
        jitter = np.random.default_rng(0).uniform(-0.15, 0.15, ok.sum())
        ax.scatter(x[ok] + jitter, errors[ok], s=6, c=w, cmap="Greys", vmin=-0.2, vmax=1.0,
                   alpha=0.6, linewidths=0)


def plot_convergence(axes, steps, particles=None, label=None, color=None, show_particles=True):
    """Rows ADD-S [mm], position [mm], orientation [deg] over measurement index, with the
    top-K particles' errors as a weight-shaded scatter (paper Fig. 4)."""
    n_vis = max([s["index"] for s in steps if s["phase"] in ("prior", "vision")] or [0])
    for ax, (key, scale, ylabel) in zip(axes, ERROR_ROWS, strict=False):
        if show_particles and particles is not None and ("particles_" + key) in particles:
            _particle_scatter(ax, particles, key, scale)
        i, y = _curve(steps, key, scale)
        ax.plot(i, y, "-o", ms=3, lw=1.5, label=label, color=color)
        ax.axvline(n_vis + 0.5, color="0.6", ls=":", lw=1)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("measurement index (vision | contact)")


# ----------------------------------------------------------------------------- belief
def project_to_image(points_W, K, X_WC):
    """(M, 3) world points -> (M, 2) pixel coordinates (u, v) and (M,) camera depth."""
    X_CW = np.linalg.inv(np.asarray(X_WC))
    P = np.c_[np.asarray(points_W, float), np.ones(len(points_W))] @ X_CW.T
    z = P[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * P[:, 0] / z + K[0, 2]
        v = K[1, 1] * P[:, 1] / z + K[1, 2]
    return np.c_[u, v], z


def _belief_panels(particles, steps) -> list[tuple[str, int]]:
    """(title, measurement index) of the belief figure's panels: ``steps`` (negative indices
    count from the end), else after the vision phase and the last step."""
    step_v = int(particles["vision_step"])
    poses = particles.get("particles_poses")
    n_steps = poses.shape[0] if poses is not None else step_v + 1
    if steps:
        idx = sorted({(int(k) % n_steps) for k in steps})
        return [(("after vision " if k == step_v else "") + f"(step {k})", k) for k in idx]
    panels = [(f"after vision (step {step_v})", step_v)]
    if n_steps - 1 != step_v:
        panels.append((f"final (step {n_steps - 1})", n_steps - 1))
    return panels


def _particles_on_image(ax, p, w, hole_z, K, X_WC):
    """Particle positions at the block-top height, sized by weight, with heading arrows
    coloured by yaw (orientation modes show as colours); returns (scatter, (M, 2) pixels)."""
    ok = np.all(np.isfinite(p), axis=1) & np.isfinite(w)
    uv, _ = project_to_image(np.c_[p[ok, :2], np.full(ok.sum(), hole_z)], K, X_WC)
    ww = w[ok] / w[ok].max() if ok.any() and w[ok].max() > 0 else w[ok]
    heading = np.c_[np.cos(p[ok, 2]), np.sin(p[ok, 2])]
    tip = np.c_[p[ok, :2] + HEADING_M * heading, np.full(ok.sum(), hole_z)]
    uv_tip, _ = project_to_image(tip, K, X_WC)
    yaw_deg = np.degrees(p[ok, 2])
    sc = ax.scatter(uv[:, 0], uv[:, 1], s=6 + 30 * ww, c=yaw_deg, cmap="twilight",
                    vmin=-180, vmax=180, alpha=0.9, linewidths=0.3, edgecolors="k")
    ax.quiver(uv[:, 0], uv[:, 1], uv_tip[:, 0] - uv[:, 0], uv_tip[:, 1] - uv[:, 1], yaw_deg,
              cmap="twilight", clim=(-180, 180), angles="xy", scale_units="xy", scale=1,
              width=0.004)
    return sc, uv


def _truth_on_image(ax, true_pose, hole_z, K, X_WC):
    """The ground truth as a red cross with a yaw arrow; returns its (1, 2) pixel."""
    x, y, yaw = true_pose
    g_uv, _ = project_to_image(np.array([[x, y, hole_z]]), K, X_WC)
    tip = [[x + HEADING_M * np.cos(yaw), y + HEADING_M * np.sin(yaw), hole_z]]
    g_tip, _ = project_to_image(np.array(tip), K, X_WC)
    ax.annotate("", xy=g_tip[0], xytext=g_uv[0],
                arrowprops={"arrowstyle": "->", "color": "r", "lw": 2})
    ax.plot(g_uv[0, 0], g_uv[0, 1], "r+", ms=12, mew=2, label="ground truth (arrow: yaw)")
    return g_uv


def _zoom(ax, pts, image_shape) -> None:
    """Zoom on ``pts`` (the belief and the truth), at least 24 px wide, inside the image."""
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    c = 0.5 * (pts.min(0) + pts.max(0))
    half = max(12.0, 0.5 * float(np.max(pts.max(0) - pts.min(0))) + 6.0)
    ax.set_xlim(max(-0.5, c[0] - half), min(image_shape[1] - 0.5, c[0] + half))
    ax.set_ylim(min(image_shape[0] - 0.5, c[1] + half), max(-0.5, c[1] - half))


def plot_belief_depth(fig, particles, title="", steps=None):
    """The particle belief over the depth image: positions of the top-K particles projected at
    the block-top height, shaded by weight; at measurement indices ``steps`` (default: after
    the vision phase and the last step; negative indices count from the end)."""
    depth = particles.get("vision_depth")
    if depth is None or depth.ndim != 2:
        return False
    K, X_WC = particles["vision_K"], particles["vision_X_WC"]
    hole_z = float(particles["vision_hole_z"])
    poses, w = particles.get("particles_poses"), particles.get("particles_w")
    panels = _belief_panels(particles, steps)
    axs = fig.subplots(1, len(panels), squeeze=False)[0]
    valid = particles.get("vision_valid")
    img = np.where(valid, depth, np.nan) if valid is not None else depth
    for ax, (name, s) in zip(axs, panels, strict=True):
        ax.imshow(img, cmap="viridis")
        if poses is not None:
            sc, uv = _particles_on_image(ax, poses[s], w[s], hole_z, K, X_WC)
        g_uv = _truth_on_image(ax, particles["gt"], hole_z, K, X_WC)
        ax.set_title(name, fontsize=9)
        _zoom(ax, np.vstack([uv, g_uv]) if poses is not None else g_uv, depth.shape)
        legend_outside(ax, below=True)
    if poses is not None:
        fig.colorbar(sc, ax=list(axs), shrink=0.8, label="particle yaw (°); size: weight")
    fig.suptitle(title or "particle belief over the depth image", fontsize=10)
    return True


# ----------------------------------------------------------------------------- per episode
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
            fig.savefig(out / "belief_depth.png", dpi=110, bbox_inches="tight")
        plt.close(fig)


# ----------------------------------------------------------------------------- per sweep
def report_figures(data: dict, rows: list[dict]) -> list[tuple[str, str]]:
    """Draw the sweep report's figures into ``data["dir"]``; returns (file, caption) pairs in
    the report's order."""
    plt = _plt()
    made: list[tuple[str, str]] = []
    example = _example_scenario(data)
    if example is not None:
        parts = load_particles(example)
        made += _fig4_convergence(plt, data["dir"], example, parts)
        made += _fig_belief_depth(plt, data, example, parts)
        made += _fig5_ig_vs_map(plt, data, example, parts)
    if data["ok"]:
        made += _fig_convergence_mean(plt, data)
    made += _fig6_probes_insertion(plt, data, rows)
    return made


def _example_scenario(data: dict) -> dict | None:
    """The example episode: ``ours`` (else the first method) on the report's example geometry
    (else the first one), lowest pose and seed, preferring one that kept its particles."""
    rep = data["report"]
    geometry = rep.get("example_geometry")
    if geometry not in data["geometries"]:
        geometry = None
    if any(r["method"] == rep["ours"] for r in data["ok"]):
        method = rep["ours"]
    else:
        method = (data["methods"] or [None])[0]
    if not method:
        return None
    cands = [r for r in data["ok"]
             if r["method"] == method and (geometry is None or r["geometry"] == geometry)]
    if not cands:
        return None
    cands.sort(key=lambda r: (load_particles(r) is None, data["geometries"].index(r["geometry"]),
                              r.get("pose_index", 0), r.get("seed", 0)))
    return cands[0]


def _fig4_convergence(plt, d: Path, ex: dict, parts) -> list[tuple[str, str]]:
    """Fig. 4: pose convergence of the example scenario."""
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    plot_convergence(axes, ex["steps"], parts, label=ex["method"])
    fig.suptitle(f"{ex['method']} on {ex['geometry']} (pose {ex['pose_index']}, seed "
                 f"{ex['seed']}): estimate (line) and top particles (dots, darker = heavier)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(d / "fig4_convergence.png", dpi=120)
    plt.close(fig)
    return [("fig4_convergence.png",
             f"Fig. 4-style pose convergence, {ex['method']} on {ex['geometry']}")]


def _fig_belief_depth(plt, data: dict, ex: dict, parts) -> list[tuple[str, str]]:
    """The example's particle belief over its last vision-phase depth image."""
    if parts is None or parts.get("vision_depth") is None:
        return []
    made = []
    fig = plt.figure(figsize=(9, 4.2))
    title = f"{ex['method']} on {ex['geometry']}: particle belief over the depth image"
    if plot_belief_depth(fig, parts, title, steps=data["report"].get("belief_steps")):
        fig.savefig(data["dir"] / "belief_depth.png", dpi=120, bbox_inches="tight")
        made.append(("belief_depth.png", "Particle belief (top particles, heading ticks) over "
                                         "the last vision-phase depth image"))
    plt.close(fig)
    return made


def _fig5_ig_vs_map(plt, data: dict, ex: dict, parts) -> list[tuple[str, str]]:
    """Fig. 5: ``ours`` vs the MAP-probing variant on the example scenario."""
    same = [r for r in data["ok"]
            if r["method"] == data["report"]["map_variant"] and r["geometry"] == ex["geometry"]
            and r.get("pose_index") == ex.get("pose_index") and r.get("seed") == ex.get("seed")]
    if not same:
        return []
    other = same[0]
    fig, axes = plt.subplots(3, 2, figsize=(10, 7.5), sharex=True, sharey="row")
    plot_convergence(axes[:, 0], ex["steps"], parts, label=ex["method"], color="C0")
    plot_convergence(axes[:, 1], other["steps"], load_particles(other), label=other["method"],
                     color="C3")
    axes[0, 0].set_title(ex["method"], fontsize=10)
    axes[0, 1].set_title(other["method"], fontsize=10)
    fig.suptitle(f"{ex['method']} vs {other['method']} from the same vision belief "
                 f"({ex['geometry']}, pose {ex['pose_index']}, seed {ex['seed']})", fontsize=9)
    fig.tight_layout()
    fig.savefig(data["dir"] / "fig5_ig_vs_map.png", dpi=120)
    plt.close(fig)
    return [("fig5_ig_vs_map.png",
             f"Fig. 5-style {ex['method']} vs {other['method']} on one scenario")]


def method_color(i: int):
    """The colour of the i-th method: matplotlib's C0-C9, then tab20's light shades of the
    same hues (C10 would repeat C0)."""
    if i < 10:
        return f"C{i}"
    import matplotlib

    return matplotlib.colormaps["tab20"]((2 * (i - 10) + 1) % 20)


def _mean_curves(axes_col, data: dict, geometry: str) -> None:
    """Mean error curves of every method on one geometry (one column of axes), each with its
    95 % bootstrap band over episodes (:func:`stats.curve_ci`); an episode that stopped
    before the last index counts with its last estimate."""
    seed = int(data["report"].get("bootstrap_seed", 0))
    for mi, m in enumerate(data["methods"]):
        rs = [r for r in data["ok"]
              if r["method"] == m and r["geometry"] == geometry and r.get("steps")]
        if not rs:
            continue
        n_steps = max(len(r["steps"]) for r in rs)
        for ax, (key, scale, _) in zip(axes_col, MEAN_ROWS, strict=False):
            curves = np.full((len(rs), n_steps), np.nan)
            for j, r in enumerate(rs):
                _, y = _curve(r["steps"], key, scale)
                curves[j, : len(y)] = y
                if len(y):  # an episode that stopped keeps its last estimate
                    curves[j, len(y):] = y[-1]
            mu, lo, hi = stats.curve_ci(curves, stats.stat_rng(seed, "curve", m, geometry, key))
            x = np.arange(n_steps)
            ax.plot(x, mu, "-", color=method_color(mi), label=m)
            ax.fill_between(x, lo, hi, color=method_color(mi), alpha=0.15, linewidth=0)


def _fig_convergence_mean(plt, data: dict) -> list[tuple[str, str]]:
    """Mean convergence over measurement index, per geometry (columns) and method (colours),
    with 95 % bootstrap bands; the legend right of the last column."""
    geoms = data["geometries"]
    fig, axes = plt.subplots(3, len(geoms), figsize=(4 * len(geoms) + 1.5, 7.5), sharex=True,
                             squeeze=False)
    for gi, g in enumerate(geoms):
        _mean_curves(axes[:, gi], data, g)
        axes[0, gi].set_title(g, fontsize=10)
        for ri, (_, _, ylabel) in enumerate(MEAN_ROWS):
            axes[ri, gi].grid(alpha=0.3)
            if gi == 0:
                axes[ri, gi].set_ylabel(ylabel)
        axes[-1, gi].set_xlabel("measurement index")
    legend_outside(axes[0, -1])
    fig.suptitle("mean over poses × seeds (an episode that stopped probing keeps its last "
                 "estimate), band: 95 % bootstrap interval of the mean",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(data["dir"] / "convergence_mean.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return [("convergence_mean.png",
             "Mean convergence over measurement index per geometry and method (an episode that "
             "stopped keeps its last estimate; band: 95 % bootstrap interval of the mean over "
             "episodes)")]


def _bar_offsets(n_methods: int) -> tuple[float, np.ndarray]:
    """Bar width and per-method offsets of grouped bars."""
    wd = 0.8 / max(1, n_methods)
    return wd, (np.arange(n_methods) - (n_methods - 1) / 2) * wd


def _probes_bars(ax, data: dict, thr: float, methods: list) -> None:
    """Mean probes to ADD-S <= ``thr`` mm per geometry and contact method, over the episodes
    that reached it, with 95 % bootstrap error bars (✗: how many never did)."""
    geoms = data["geometries"]
    x = np.arange(len(geoms))
    wd, off = _bar_offsets(len(methods))
    seed = int(data["report"].get("bootstrap_seed", 0))
    for mi, m in enumerate(methods):
        vals, err, never = [], [[], []], []
        for g in geoms:
            v = [probes_to(r.get("steps") or [], thr, scale=1e3)
                 for r in data["ok"] if r["method"] == m and r["geometry"] == g]
            reached = [t for t in v if t is not None]
            c = stats.mean_ci(reached, stats.stat_rng(seed, "probes", m, g), n_resamples=2000)
            mu = np.nan if c["mean"] is None else c["mean"]
            lo, hi = c["ci"] if c["ci"] is not None else (mu, mu)
            vals.append(mu)
            err[0].append(mu - lo)
            err[1].append(hi - mu)
            never.append(len(v) - len(reached))
        bars = ax.bar(x + off[mi], vals, wd, yerr=np.asarray(err), capsize=2, label=m,
                      color=method_color(data["methods"].index(m)), error_kw={"lw": 0.8})
        for b, ne in zip(bars, never, strict=True):
            if ne:
                ax.annotate(f"{ne}✗", (b.get_x() + b.get_width() / 2, 0), ha="center",
                            va="bottom", fontsize=6, rotation=90)  # narrow bars: upright
    top = max([r["summary"].get("num_probes", 0) for r in data["ok"]] or [1])
    ax.set_ylim(0, max(1, top) + 0.5)
    ax.set_ylabel(f"probes to ADD-S ≤ {thr:g} mm")
    ax.set_xticks(x, geoms)
    legend_outside(ax)
    ax.grid(alpha=0.3, axis="y")


def _insertion_bars(ax, data: dict, rows: list[dict], methods: list) -> None:
    """Insertion success rate (within the attempts) per geometry and method, with 95 % Wilson
    error bars."""
    geoms = data["geometries"]
    x = np.arange(len(geoms))
    wd, off = _bar_offsets(len(methods))
    by = {(r["geometry"], r["method"]): r for r in rows}
    for mi, m in enumerate(methods):
        rate, err = [], [[], []]
        for g in geoms:
            r = by.get((g, m))
            ci = None if r is None else stats.wilson_interval(r["insert_success"], r["insert_n"])
            if ci is None:
                rate.append(np.nan)
                err[0].append(0.0)
                err[1].append(0.0)
                continue
            p = 100 * r["insert_success"] / r["insert_n"]
            rate.append(p)
            err[0].append(p - 100 * ci[0])
            err[1].append(100 * ci[1] - p)
        ax.bar(x + off[mi], rate, wd, yerr=np.asarray(err), capsize=2, label=m,
               color=method_color(data["methods"].index(m)), error_kw={"lw": 0.8})
    ax.set_ylim(0, 105)
    ax.set_ylabel("insertion success (%)")
    ax.set_xticks(x, geoms)
    legend_outside(ax)
    ax.grid(alpha=0.3, axis="y")


def _fig6_probes_insertion(plt, data: dict, rows: list[dict]) -> list[tuple[str, str]]:
    """Fig. 6: probes to the report's ADD-S threshold, and insertion successes."""
    contact_methods = [m for m in data["methods"]
                       if any(r["method"] == m and r["summary"].get("num_probes", 0) > 0
                              for r in data["ok"])]
    ins_methods = [m for m in data["methods"] if any(r["method"] == m for r in rows)]
    if not (data["ok"] and ins_methods):
        return []
    thr = float(data["report"].get("probes_threshold_mm") or 2.0)
    width = min(14.0, max(7.0, 2.4 * len(data["geometries"])))
    fig, axes = plt.subplots(2, 1, figsize=(width, 6.5))
    _probes_bars(axes[0], data, thr, contact_methods)
    _insertion_bars(axes[1], data, rows, ins_methods)
    fig.tight_layout()
    fig.savefig(data["dir"] / "fig6_probes_insertion.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return [("fig6_probes_insertion.png",
             f"Fig. 6-style mean probes to ADD-S ≤ {thr:g} mm (✗: episodes that never reached "
             f"it) and insertion success rates; error bars: 95 % bootstrap / Wilson intervals")]
