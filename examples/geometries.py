"""Top views of the five built-in peg/hole pairs -> examples/geometries.png.

Top row: the hole block seen from above (frame O, mm) with the pocket and the outlines of
its exact convex pieces (those Drake gets for point contact); the peg profile drawn inside
the pocket at the identity pose. Bottom row: the peg profile alone with its yaw symmetry
group. Run: ``.venv/bin/python examples/geometries.py``.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bctoolkit.core.config import build  # noqa: E402

KINDS = ["rectangle", "ellipse", "rectangle_teeth", "ellipse_teeth", "arch"]


def _ring_mm(poly):
    return 1e3 * np.asarray(poly.exterior.coords)


def main(out: Path | None = None) -> Path:
    """Draw the figure to ``out`` (default: examples/geometries.png next to this script)."""
    out = Path(__file__).with_name("geometries.png") if out is None else out
    fig, axes = plt.subplots(2, len(KINDS), figsize=(3.2 * len(KINDS), 6.6))
    for j, kind in enumerate(KINDS):
        g = build("geometry", {"kind": kind})
        ax = axes[0, j]
        F = _ring_mm(g.block_footprint)
        ax.fill(F[:, 0], F[:, 1], color="0.75", zorder=0)
        # convex pieces of the wall layer (top faces at z = 0)
        for v in g.convex_pieces():
            if np.isclose(v[:, 2].max(), 0.0):
                top = 1e3 * v[np.isclose(v[:, 2], 0.0), :2]
                top = np.vstack([top, top[:1]])
                ax.plot(top[:, 0], top[:, 1], color="0.45", lw=0.4, zorder=1)
        P = _ring_mm(g.pocket_profile)
        ax.fill(P[:, 0], P[:, 1], color="white", zorder=2)
        ax.plot(P[:, 0], P[:, 1], color="k", lw=0.8, zorder=3)
        S = _ring_mm(g.peg_profile)
        ax.fill(S[:, 0], S[:, 1], color="tab:orange", alpha=0.6, zorder=4)
        ax.set_title(f"{kind}\nhole block, {len(g.convex_pieces())} convex pieces", fontsize=9)
        ax.set_xlim(-40, 40)
        ax.set_ylim(-40, 40)
        ax.set_aspect("equal")
        ax.set_xlabel("x_O [mm]", fontsize=8)
        ax.tick_params(labelsize=7)

        ax = axes[1, j]
        ax.fill(S[:, 0], S[:, 1], color="tab:orange", alpha=0.8)
        ax.plot(P[:, 0], P[:, 1], color="k", lw=0.6, ls="--")
        b = g.peg_profile.bounds
        sym = ", ".join(f"{np.rad2deg(s):.0f}°" for s in g.symmetry)
        ax.set_title(f"peg {1e3 * (b[2] - b[0]):.1f} × {1e3 * (b[3] - b[1]):.1f} mm\n"
                     f"C{g.symmetry_order}: {{{sym}}}", fontsize=9)
        ax.plot([0], [0], "k+", ms=8)
        ax.arrow(0, 0, 6, 0, width=0.15, color="tab:red")
        ax.set_xlim(-20, 20)
        ax.set_ylim(-20, 20)
        ax.set_aspect("equal")
        ax.set_xlabel("x_T [mm]", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0, 0].set_ylabel("y_O [mm]", fontsize=8)
    axes[1, 0].set_ylabel("y_T [mm]", fontsize=8)
    fig.suptitle("bctoolkit geometries: pocket = peg grown by the 0.5 mm clearance (dashed); "
                 "80 × 80 × 40 mm block, 25 mm pocket", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(main())
