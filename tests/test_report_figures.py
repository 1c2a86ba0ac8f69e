"""The report's figures: every mean drawn with its 95 % interval (bands, error bars) and no
legend over the data (each legend's box outside every axes' box)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from bctoolkit.experiments import stats
from bctoolkit.experiments.report import write_report
from bctoolkit.experiments.store import ResultsStore

METHODS = {"BC-IG": 2.0, "BC-MAP": 3.0, "BCv-SMC": 5.0}  # median final ADD-S (mm)
GEOMS = ("rect", "arch")


def _steps(rng, final_mm, probes):
    vis = final_mm * 2.0
    out = [{"index": 0, "phase": "prior", "add_s_m": 0.02, "pos_err_m": 0.01, "rot_err_rad": 1.0,
            "rot_err_sym_rad": 1.0},
           {"index": 1, "phase": "vision", "frame": 1, "add_s_m": vis * 1e-3,
            "pos_err_m": vis * 5e-4, "rot_err_rad": 0.1, "rot_err_sym_rad": 0.1}]
    for j in range(probes):
        v = vis + (final_mm - vis) * (j + 1) / probes
        out.append({"index": 2 + j, "phase": "contact", "probe": j + 1, "add_s_m": v * 1e-3,
                    "pos_err_m": v * 5e-4, "rot_err_rad": 0.05, "rot_err_sym_rad": 0.05})
    return out


def _fixture(d):
    rng = np.random.default_rng(4)
    with ResultsStore(d) as st:
        for g in GEOMS:
            for m, med in METHODS.items():
                probes = 0 if m == "BCv-SMC" else 3
                for i in range(8):
                    a = med * rng.lognormal(0.0, 0.3)
                    st.append({"key": f"{g}-{m}-{i}", "status": "ok", "method": m,
                               "geometry": g, "pose_index": i, "seed": 0, "episode_dir": None,
                               "summary": {"add_s_m": a * 1e-3, "pos_err_m": a * 5e-4,
                                           "rot_err_rad": math.radians(a),
                                           "rot_err_sym_rad": math.radians(a),
                                           "inserted": bool(rng.random() < 0.7),
                                           "num_probes": probes, "wall_s": 1.0, "timings": {}},
                               "steps": _steps(rng, a, probes)})
    (d / "sweep.yaml").write_text(yaml.safe_dump({"name": "figs",
                                                  "resolved": {"methods": list(METHODS)},
                                                  "report": {"probes_threshold_mm": 6.0}}))


@pytest.fixture
def figures(tmp_path, monkeypatch):
    """The report's matplotlib figures, kept as they are closed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kept = {}
    close = plt.close

    def keep(fig=None):
        if fig is not None and hasattr(fig, "axes"):
            fig.canvas.draw()
            fig.kept_renderer = fig.canvas.get_renderer()  # the Agg canvas goes with close
            kept[len(kept)] = fig
        return close(fig)

    monkeypatch.setattr(plt, "close", keep)
    _fixture(tmp_path)
    write_report(tmp_path)
    names = {"convergence_mean": None, "fig6": None}
    for fig in kept.values():
        title = fig._suptitle.get_text() if fig._suptitle is not None else ""
        if "bootstrap interval of the mean" in title:
            names["convergence_mean"] = fig
        elif any("insertion success" in ax.get_ylabel() for ax in fig.axes):
            names["fig6"] = fig
    return names, list(kept.values())


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_no_legend_covers_an_axes(figures):
    _, figs = figures
    n = 0
    for fig in figs:
        r = fig.kept_renderer
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        for leg in legends + list(fig.legends):
            box = leg.get_window_extent(r)
            for ax in fig.axes:
                if ax.get_label() == "<colorbar>":
                    continue
                assert not _overlap(box, ax.get_window_extent(r)), (fig, ax.get_title())
            n += 1
    assert n >= 3  # convergence_mean and both panels of fig6


def test_convergence_bands_are_the_bootstrap_interval(figures):
    names, _ = figures
    fig = names["convergence_mean"]
    ax = fig.axes[0]  # ADD-S on rect
    bands = ax.collections
    assert len(bands) == len(METHODS)  # one band per method
    verts = bands[0].get_paths()[0].vertices  # BC-IG's band: (step, low) then (step, high)
    assert np.ptp(verts[:, 1]) > 0
    line = ax.get_lines()[0]
    x, mu = line.get_xdata(), line.get_ydata()
    inside = [np.min(verts[verts[:, 0] == xi, 1]) - 1e-9 <= yi
              <= np.max(verts[verts[:, 0] == xi, 1]) + 1e-9 for xi, yi in zip(x, mu, strict=True)
              if (verts[:, 0] == xi).any()]
    assert inside and all(inside)


def test_fig6_bars_carry_interval_error_bars(figures):
    names, _ = figures
    probes_ax, ins_ax = names["fig6"].axes
    for ax in (probes_ax, ins_ax):
        bars = [c for c in ax.containers if type(c).__name__ == "BarContainer"]
        errs = [c for c in ax.containers if type(c).__name__ == "ErrorbarContainer"]
        assert bars and len(errs) == len(bars)
    # the insertion panel's error bars are the Wilson intervals of the rates (%)
    seg = [c for c in ins_ax.containers if type(c).__name__ == "ErrorbarContainer"][0]
    heights = [b.get_height() for b in
               [c for c in ins_ax.containers if type(c).__name__ == "BarContainer"][0]]
    ends = seg.lines[2][0].get_segments()
    for h, s in zip(heights, ends, strict=True):
        k = round(h / 100 * 8)
        lo, hi = stats.wilson_interval(k, 8)
        assert (s[0][1], s[1][1]) == pytest.approx((100 * lo, 100 * hi))


def test_twelve_methods_get_twelve_colours():
    from matplotlib.colors import to_rgba

    from bctoolkit.experiments.plots import method_color

    colours = {to_rgba(method_color(i)) for i in range(12)}
    assert len(colours) == 12


def test_mean_curves_carry_a_stopped_episode_forward():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bctoolkit.experiments.plots import _mean_curves

    def rec(vals):
        return {"method": "A", "geometry": "g", "steps": [
            {"index": i, "add_s_m": v * 1e-3, "pos_err_m": v * 1e-3, "rot_err_sym_rad": 0.0}
            for i, v in enumerate(vals)]}

    fig, axes = plt.subplots(3, 1)
    data = {"report": {}, "methods": ["A"], "ok": [rec([4.0, 2.0]), rec([4.0, 3.0, 1.0, 0.0])]}
    _mean_curves(axes, data, "g")
    y = axes[0].get_lines()[0].get_ydata()
    np.testing.assert_allclose(y, [4.0, 2.5, 1.5, 1.0])  # the short episode stays at 2 mm
    plt.close(fig)
