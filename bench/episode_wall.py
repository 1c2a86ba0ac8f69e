"""Episode wall time of one method on a small sweep, this tree vs a baseline tree, same run.

    python bench/episode_wall.py --baseline /path/to/other/checkout [--method BC-IG]

Record (bench/results/episode_wall.json): ``episode_wall`` {method, workers: 2} in s, the mean
over the sweep's episodes of the episode's own wall time (``summary.wall_s``), baseline the
same sweep run on the baseline tree's code (``PYTHONPATH``) in the same run, in the order
baseline, this tree, this tree, baseline (``--rounds 2``, so that a drift of the shared
machine's load weighs on both alike; ``--rounds 1``: baseline then this tree), with the mean
per-phase split of both (``summary.timings``: vision observation and update, action
selection, probes, contact updates, insertion, build, metrics), the process wall time per
episode (``wall_s``: with the worker's start-up), the git commits and the load average.

The sweep: table1_small's BC-IG settings (N = 1000, 5 MH sweeps, 3 frames, 6 probes) on 2
geometries x 2 hole poses of the tuning pose seed (7), inference seed 100, 2 workers. Only
timings are compared here; results are compared by the golden sweep, not by this record.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _common import Bench  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PHASES = ("vision_obs_s", "vision_update_s", "select_s", "probe_s", "contact_update_s",
          "insert_s", "build_s", "metrics_s")
VARIANTS = {"BC-IG": {"estimator": {"kind": "smc", "num_particles": 1000, "mh_sweeps": 5},
                      "policy": {"kind": "info_gain"}}}


def sweep_yaml(tree: Path, method: str, workers: int) -> str:
    """The sweep config (JSON is YAML) on ``tree``'s configs/episode.yaml."""
    return json.dumps({
        "name": f"episode_wall_{method}", "base": str(tree / "configs" / "episode.yaml"),
        "episode": {"vision": {"frames": 3}, "budget": {"probes": 6}},
        "variants": {method: VARIANTS[method]},
        "geometries": ["rectangle_teeth", "arch"], "poses": {"count": 2, "seed": 7},
        "seeds": [100], "executor": {"kind": "local", "workers": workers}, "record": False})


def run_sweep(tree: Path, method: str, workers: int, out: Path) -> list[dict]:
    """Run the sweep with ``tree``'s code; its per-episode records."""
    cfg = out.with_suffix(".yaml")
    cfg.write_text(sweep_yaml(tree, method, workers))
    env = {**os.environ, "PYTHONPATH": str(tree)}
    exe = Path(sys.executable).parent / "bctoolkit"
    subprocess.run([str(exe), "ablate", str(cfg), "--out", str(out)], cwd=tree, env=env,
                   check=True, stdout=subprocess.DEVNULL)
    rows = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines() if x]
    return [r for r in rows if r.get("method") == method]


def summarise(rows: list[dict]) -> dict:
    """Mean episode wall [s], process wall per episode and the mean of each phase."""
    s = [r["summary"] for r in rows]
    return {"episodes": len(rows),
            "wall_s": float(np.mean([x["wall_s"] for x in s])),
            "wall_s_std": float(np.std([x["wall_s"] for x in s])),
            "process_wall_s": float(np.mean([r["wall_s"] for r in rows])),
            "phases_s": {p: float(np.mean([x["timings"].get(p, 0.0) for x in s]))
                         for p in PHASES}}


def commit(tree: Path) -> str:
    out = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"],
                         capture_output=True, text=True)
    return out.stdout.strip()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", required=True, type=Path, help="checkout of the baseline code")
    ap.add_argument("--method", default="BC-IG", choices=sorted(VARIANTS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2, choices=(1, 2),
                    help="1: baseline then this tree; 2: baseline, this, this, baseline (ABBA)")
    args = ap.parse_args()
    b = Bench("episode_wall")
    trees = {"baseline": args.baseline.resolve(), "new": ROOT}
    rows = {"baseline": [], "new": []}
    with tempfile.TemporaryDirectory() as tmp:
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        for i, k in enumerate(("baseline", "new", "new", "baseline")[: 2 * args.rounds]):
            rows[k] += run_sweep(trees[k], args.method, args.workers, Path(tmp) / f"{k}{i}")
        load1 = os.getloadavg()[0]
    base, new = summarise(rows["baseline"]), summarise(rows["new"])
    b.record("episode_wall", {"method": args.method, "workers": args.workers}, new["wall_s"],
             "s", baseline=f"baseline tree {commit(args.baseline)}",
             baseline_value=base["wall_s"], commit=commit(ROOT), new=new, old=base,
             loadavg_1min=load0, loadavg_1min_after=load1,
             sweep_s=time.perf_counter() - t0)
    for name, x in (("baseline", base), ("this tree", new)):
        ph = ", ".join(f"{k[:-2]} {v:.2f}" for k, v in x["phases_s"].items())
        print(f"{name}: {x['wall_s']:.2f} s/episode ({x['episodes']} episodes): {ph}")
    print(f"load {load0:.1f} -> {load1:.1f}")
    b.write()


if __name__ == "__main__":
    main()
