"""A scripted probe sequence in the Drake iiwa world, then a plot of what the robot saw.

Runs ``configs/scripted_probes.yaml`` (depth frames, a sweep of guarded probes across the hole
block, an insertion at the true pose) through :func:`bctoolkit.sim.scripted.run_scripted`,
reads the HDF5 recording back and plots the wrist depth image and, per probe, the F/T force
time series (sensor frame S) with the stop height.

    python examples/probe_sequence.py [--out examples/probe_sequence.png] [--set k=v ...]
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bctoolkit.sim.replay import read_recording  # noqa: E402
from bctoolkit.sim.scripted import run_scripted  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=str(ROOT / "configs" / "scripted_probes.yaml"))
    ap.add_argument("--out", default=str(ROOT / "examples" / "probe_sequence.png"))
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        rec = run_scripted(args.config, args.overrides, tmp)
        data = read_recording(rec)
    events = data["events"]
    depth = next(p for k, p in events if k == "depth")
    probes = [p for k, p in events if k == "probe"]
    inserts = [p for k, p in events if k == "insert"]
    import yaml

    hole_z = float(yaml.safe_load(data["attrs"]["scenario_yaml"])["geometry"]["block_height"])

    fig = plt.figure(figsize=(13, 6.5), constrained_layout=True)
    gs = fig.add_gridspec(2, 3)
    ax = fig.add_subplot(gs[:, 0])
    d_mm = np.where(depth.valid, depth.depth, np.nan) * 1e3
    far = d_mm[d_mm > 150.0]  # the block and the table (the peg tip shows at the top edge)
    im = ax.imshow(d_mm, cmap="viridis", vmin=np.nanpercentile(far, 1),
                   vmax=np.nanpercentile(far, 99))
    fig.colorbar(im, ax=ax, shrink=0.7, label="depth [mm] (white: no return)")
    ax.set_title(f"wrist depth, {100 * depth.valid.mean():.0f}% valid")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")

    axf = fig.add_subplot(gs[0, 1:])
    axz = fig.add_subplot(gs[1, 1:])
    colors = plt.cm.tab10(np.linspace(0, 1, 10))
    for i, o in enumerate(probes):
        a = o.action
        lab = (f"a=({1e3 * a.dx:.0f}, {1e3 * a.dy:.0f} mm, {np.degrees(a.dtheta):.0f}°): "
               f"{o.stop_reason.value}")
        axf.plot(o.t, o.wrench_S[:, 2], color=colors[i % 10], lw=1.2, label=lab)
        axf.plot(o.t, np.linalg.norm(o.wrench_S[:, :2], axis=1), color=colors[i % 10], lw=0.8,
                 ls=":")
        axz.plot(o.t, 1e3 * (o.X_WT[:, 2, 3] - hole_z), color=colors[i % 10], lw=1.2)
        axz.plot(o.t[-1], 1e3 * (o.X_WT[-1, 2, 3] - hole_z), "o", color=colors[i % 10])
    axf.set_ylabel("f_z in S [N] (dotted: |f_xy|)")
    axf.set_title("guarded probes: tared F/T force (sensor frame, z along the tool), "
                  "around contact")
    t_stop = [o.t[-1] for o in probes if o.in_contact]
    if t_stop:
        axf.set_xlim(min(t_stop) - 0.03, max(t_stop) + 0.01)
    axf.legend(fontsize=7, loc="upper left")
    axz.axhline(0.0, color="k", lw=0.6)
    axz.set_ylabel("observed tip height above block top [mm]")
    axz.set_xlabel("t since start of descent [s]")
    if inserts:
        r = inserts[0][1]
        axz.set_title(f"insertion at the true pose: {'success' if r.success else 'fail'} "
                      f"({r.reason}, depth {1e3 * r.final_depth:.1f} mm)")
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
