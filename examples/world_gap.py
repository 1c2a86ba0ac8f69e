"""The world-gap table and figure from a ``configs/world-gap.yaml`` sweep.

    python examples/world_gap.py runs/world-gap [--figure docs/world-gap.png]

Variants are named ``METHOD@CONDITION``. For each estimator and condition: the mean final
ADD-S [mm], its paired difference to the ``ideal`` condition (mean over the scenarios both
finished, with a bootstrap 90 % interval over scenarios) and the insertion success rate.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

CONDITIONS = ("ideal", "depth_noise", "hand_eye", "ft_noise", "parts", "camera", "mount",
              "kinematics", "links", "peg", "approach", "nominal", "realistic")
METHODS = ("BC-IG", "Man-UKF", "GTSAM", "ICP")


def load(path: Path) -> dict:
    """(method, condition) -> {(geometry, pose_index, seed): episode summary} of the finished
    episodes."""
    out: dict = defaultdict(dict)
    for line in (path / "results.jsonl").read_text().splitlines():
        try:
            r = json.loads(line)
        except json.JSONDecodeError:
            continue
        if r.get("status") != "ok" or "@" not in r["method"]:
            continue
        m, c = r["method"].split("@", 1)
        out[(m, c)][(r["geometry"], r["pose_index"], r["seed"])] = r["summary"]
    return out


def paired_delta(a: dict, b: dict, rng: np.random.Generator) -> tuple[float, float, float, int]:
    """Mean ADD-S difference b − a [mm] over common scenarios, its 90 % bootstrap interval, n."""
    keys = sorted(set(a) & set(b))
    if not keys:
        return np.nan, np.nan, np.nan, 0
    d = np.array([b[k]["add_s_m"] - a[k]["add_s_m"] for k in keys]) * 1e3
    boot = d[rng.integers(0, len(d), (2000, len(d)))].mean(axis=1)
    return float(d.mean()), float(np.quantile(boot, 0.05)), float(np.quantile(boot, 0.95)), len(d)


def table(res: dict) -> tuple[str, dict]:
    """Markdown table and {(method, condition): (Δ mean, lo, hi)}."""
    rng = np.random.default_rng(0)
    rows = ["| condition | " + " | ".join(f"{m} ADD-S mm (Δ vs ideal) | {m} ins."
                                          for m in METHODS) + " |",
            "|---|" + "---|---|" * len(METHODS)]
    deltas = {}
    for c in CONDITIONS:
        cells = []
        for m in METHODS:
            r = res.get((m, c), {})
            if not r:
                cells += ["–", "–"]
                continue
            add = np.mean([v["add_s_m"] for v in r.values()]) * 1e3
            ins = [bool(v.get("inserted")) for v in r.values()]
            dm, lo, hi, n = paired_delta(res.get((m, "ideal"), {}), r, rng)
            deltas[(m, c)] = (dm, lo, hi)
            dtxt = "" if c == "ideal" or n == 0 else f" ({dm:+.2f} [{lo:+.2f}, {hi:+.2f}])"
            cells += [f"{add:.2f}{dtxt}", f"{sum(ins)}/{len(ins)}"]
        rows.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(rows), deltas


def figure(deltas: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    conds = [c for c in CONDITIONS if c != "ideal"]
    fig, ax = plt.subplots(figsize=(9, 3.6))
    width = 0.8 / len(METHODS)
    for i, m in enumerate(METHODS):
        v = np.array([deltas.get((m, c), (np.nan,) * 3) for c in conds])
        x = np.arange(len(conds)) + (i - (len(METHODS) - 1) / 2) * width
        err = np.abs(v[:, 1:] - v[:, :1]).T
        ax.bar(x, v[:, 0], width, yerr=err, capsize=2, label=m)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xticks(np.arange(len(conds)), conds, rotation=20)
    ax.set_ylabel("Δ ADD-S vs ideal [mm]")
    ax.set_title("World deviations, each alone on the ideal world (mean, 90 % bootstrap)")
    ax.legend(ncol=4, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("sweep_dir", type=Path)
    ap.add_argument("--figure", type=Path, default=None)
    a = ap.parse_args()
    res = load(a.sweep_dir)
    md, deltas = table(res)
    print(md)
    if a.figure is not None:
        figure(deltas, a.figure)


if __name__ == "__main__":
    main()
