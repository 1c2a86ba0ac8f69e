"""Alg. 1 probe choice (IG select) wall time against an older implementation, same run.

Records (bench/results/smc_ig_select_speed.json; unit s, medians of alternating runs):
- ``ig_select_modes`` {K, candidates: modes}: one probe choice with the default candidate
  source (the mode candidates' build, D(a) over the rim placements, Alg. 1 over them and the
  grid) on the two-mode bench belief of bench/smc.py; baseline: the same choice by the code
  tree ``--baseline-tree`` (e.g. ``git archive`` of the commit before a speed change), run
  alternately with this tree's in two worker processes, so a load change hits both alike.
  Extra: ``same_action`` (both trees chose the same action on every run), the 1-min load.
- ``ig_select`` {K, candidates: local}: the same over the 25-action grid alone.
- ``ig_select_depth`` {K, candidates: modes, ig_depth: true}: this tree's choice with Alg. 1
  line 6 (the end-of-probe depth images, ``policy.ig_depth``); baseline: ``ig_depth: false``,
  alternately (the cost of the depth term).
- ``--depth-only`` writes bench/results/smc_ig_select_depth.json instead: ``ig_select_depth``
  {K, candidates: modes, ig_depth: true} of this tree against the baseline tree's same choice,
  alternately (a speed change of the depth term itself), with ``same_action``.
Each record has ``target_s`` (0.15 s on a 2-core machine, K = 64 without the depth term).

Run: ``git archive COMMIT bctoolkit | tar -x -C DIR`` (the tree before the change), then
``python bench/ig_select.py --baseline-tree DIR --baseline-label "COMMIT (...)" [--repeats N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(__file__))

import numpy as np  # noqa: E402
from _common import Bench  # noqa: E402

HERE = Path(__file__).resolve()
X_TRUE = [0.5585, 0.0042, 0.9]  # bench/smc.py's bench pose
CASES = {"modes": {"candidates": {"source": "modes"}},
         "local": {"candidates": {"source": "local", "center": "mean"}},
         "modes_depth": {"candidates": {"source": "modes"}, "ig_depth": True}}


def _chooser(case: str, K: int):
    """This process' (its PYTHONPATH tree's) probe choice on bench/smc.py's belief."""
    from bctoolkit.core.belief import ParticleBelief
    from bctoolkit.core.config import ScenarioConfig, build
    from bctoolkit.core.pose import wrap_yaw
    from bctoolkit.core.task import TaskModel

    task = TaskModel.from_config(ScenarioConfig())
    rng, n = np.random.default_rng(7), 2000
    m = rng.choice(np.asarray((0.0, np.pi)), size=n)
    p = np.asarray(X_TRUE) + np.column_stack([rng.normal(0, 1.5e-3, n),
                                              rng.normal(0, 1.5e-3, n), m + rng.normal(0, .05, n)])
    p[:, 2] = wrap_yaw(p[:, 2])
    belief = ParticleBelief.uniform(p)
    pol = build("policy", {"kind": "info_gain", "top_k": K, **CASES[case]}, task)

    def choose():
        return pol.select(belief, pol.candidates(belief), np.random.default_rng(0))
    return choose


def worker(case: str, K: int) -> None:
    """Serve ``go`` lines on stdin: one choice each, its wall time and action on stdout."""
    choose = _chooser(case, K)
    for line in sys.stdin:
        if line.strip() != "go":
            break
        t0 = time.perf_counter()
        a = choose()
        print(json.dumps({"t": time.perf_counter() - t0, "a": a.as_array().tolist()}),
              flush=True)


class Worker:
    def __init__(self, tree: Path, case: str, K: int):
        env = {**os.environ, "PYTHONPATH": str(tree)}
        self.p = subprocess.Popen([sys.executable, str(HERE), "--worker", case, "--K", str(K)],
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                  env=env, cwd=str(tree))

    def __call__(self) -> dict:
        self.p.stdin.write("go\n")
        self.p.stdin.flush()
        return json.loads(self.p.stdout.readline())

    def close(self) -> None:
        self.p.stdin.close()
        self.p.wait()


def alternate(f: Worker, g: Worker, repeats: int):
    """Median wall times of f and g run alternately (2 warm-up runs each), and whether they
    chose the same action every time."""
    for _ in range(2):
        f(), g()
    tf, tg, same = [], [], True
    for _ in range(repeats):
        a, b = f(), g()
        tf.append(a["t"])
        tg.append(b["t"])
        same &= a["a"] == b["a"]
    return float(np.median(tf)), float(np.median(tg)), bool(same)


def depth_only(new_tree: Path, args, sha: str) -> None:
    """The ``ig_select_depth`` record of this tree against the baseline tree, same run."""
    b = Bench("smc_ig_select_depth")
    new, old = (Worker(new_tree, "modes_depth", args.K),
                Worker(args.baseline_tree, "modes_depth", args.K))
    t_new, t_old, same = alternate(new, old, args.repeats)
    new.close(), old.close()
    b.record("ig_select_depth", {"K": args.K, "candidates": "modes", "ig_depth": True}, t_new,
             "s", baseline=args.baseline_label or args.baseline_tree.name, baseline_value=t_old,
             target_s=None, same_action=same, tree=sha, load_avg_1min=os.getloadavg()[0])
    b.write()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline-tree", type=Path, help="code tree of the older implementation")
    ap.add_argument("--baseline-label", default=None,
                    help="what the baseline tree is (default: its directory name)")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--K", type=int, default=64)
    ap.add_argument("--depth-only", action="store_true",
                    help="only ig_depth: true, this tree against the baseline tree")
    ap.add_argument("--worker", choices=sorted(CASES), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return worker(args.worker, args.K)
    if args.baseline_tree is None:
        ap.error("--baseline-tree is required")
    new_tree, K = HERE.parent.parent, args.K
    sha = subprocess.run(["git", "-C", str(new_tree), "rev-parse", "--short", "HEAD"],
                         capture_output=True, text=True).stdout.strip()
    if args.depth_only:
        return depth_only(new_tree, args, sha)
    b = Bench("smc_ig_select_speed")
    for case, name in (("modes", "ig_select_modes"), ("local", "ig_select")):
        new, old = Worker(new_tree, case, K), Worker(args.baseline_tree, case, K)
        t_new, t_old, same = alternate(new, old, args.repeats)
        new.close(), old.close()
        b.record(name, {"K": K, "candidates": case}, t_new, "s",
                 baseline=args.baseline_label or args.baseline_tree.name, baseline_value=t_old,
                 target_s=0.15, same_action=same, tree=sha, load_avg_1min=os.getloadavg()[0])
    dep, plain = Worker(new_tree, "modes_depth", K), Worker(new_tree, "modes", K)
    t_dep, t_plain, _ = alternate(dep, plain, max(3, args.repeats // 3))
    dep.close(), plain.close()
    b.record("ig_select_depth", {"K": K, "candidates": "modes", "ig_depth": True}, t_dep, "s",
             baseline="ig_depth: false", baseline_value=t_plain, target_s=None, tree=sha,
             load_avg_1min=os.getloadavg()[0])
    b.write()


if __name__ == "__main__":
    main()
