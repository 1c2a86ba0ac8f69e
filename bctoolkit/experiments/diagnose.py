"""Likelihood-at-truth diagnostics of a recorded episode (world vs. forward model).

For every recorded observation, score the ground-truth pose and ``n`` hypotheses drawn from
the prior with the estimator's own likelihood plugins, and report how the truth ranks:
``frac_above_truth`` is the fraction of prior hypotheses that score higher than the truth
(0 = the truth is the best; ~0.5 = the observation says nothing; near 1 = the model
contradicts the world). This is what makes a posterior concentrate (or not), so it is the
first thing to look at when an estimator does not converge.

    python -m bctoolkit.experiments.diagnose runs/x/episodes/BC-IG_..._s0_abcd1234 [n]

The episode directory needs ``resolved_config.yaml`` and ``recording.h5``
(``bctoolkit run`` writes both; sweeps with ``record: true``). The runner reads the ground
truth from the recording; estimators never do.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from bctoolkit.core.config import EpisodeConfig, build, load_yaml, validate
from bctoolkit.core.errors import BctoolkitError, ConfigError
from bctoolkit.core.task import TaskModel

__all__ = ["likelihood_at_truth"]


def _likelihood_cfgs(est_cfg: dict) -> tuple[dict, dict]:
    depth = est_cfg.get("depth_likelihood") or {"kind": "depth"}
    contact = est_cfg.get("joint_likelihood") or {"kind": "joint"}
    return depth, contact


def likelihood_at_truth(episode_dir, n: int = 2000, seed: int = 0, depth_cfg: dict | None = None,
                        contact_cfg: dict | None = None) -> list[dict]:
    """One row per recorded depth frame / probe: log-likelihood of the truth, of the best and
    median prior hypothesis, ``frac_above_truth``, and the probe's action and stop reason."""
    from bctoolkit.sim.replay import read_recording

    d = Path(episode_dir)
    if not (d / "recording.h5").is_file() or not (d / "resolved_config.yaml").is_file():
        raise ConfigError(
            f"{d}: needs resolved_config.yaml and recording.h5 (run with recording on)")
    cfg = validate(EpisodeConfig, load_yaml(d / "resolved_config.yaml"))
    task = TaskModel.from_config(cfg.scenario)
    rec = read_recording(d / "recording.h5")
    if rec["ground_truth"] is None or np.size(rec["ground_truth"]) != 3:
        raise ConfigError(f"{d / 'recording.h5'}: holds no ground truth (x, y, θ) to score; "
                          f"diagnose needs a recording of a simulated episode")
    gt = np.asarray(rec["ground_truth"], dtype=np.float64).reshape(3)
    dflt_d, dflt_c = _likelihood_cfgs(cfg.estimator.model_dump())
    Ld = build("likelihood", depth_cfg or dflt_d, task)
    Lc = build("likelihood", contact_cfg or dflt_c, task)
    H = np.vstack([gt[None], task.bounds.sample(int(n), np.random.default_rng(seed))])
    rows = []
    for i, (kind, obs) in enumerate(rec["events"]):
        if kind == "depth":
            ll = np.asarray(Ld.log_likelihood(H, obs), dtype=np.float64)
            row = {"event": i, "type": "depth"}
        elif kind == "probe":
            ll = np.asarray(Lc.log_likelihood(H, obs, obs.action), dtype=np.float64)
            row = {"event": i, "type": "probe", "action": obs.action.as_array().round(5).tolist(),
                   "stop_reason": obs.stop_reason.value}
        else:
            continue
        prior = ll[1:]
        fin = prior[np.isfinite(prior)]
        row.update(ll_truth=float(ll[0]), ll_best=float(fin.max()) if fin.size else None,
                   ll_median=float(np.median(fin)) if fin.size else None,
                   frac_above_truth=float(np.mean(prior > ll[0])),
                   frac_finite=float(np.mean(np.isfinite(prior))))
        rows.append(row)
    return rows


def main(argv=None) -> int:
    """``python -m bctoolkit.experiments.diagnose EPISODE_DIR [n]``; a bad input is one line on
    stderr and exit code 1."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        print(__doc__)
        return 2
    try:
        if len(argv) > 1 and (not argv[1].isdigit() or int(argv[1]) < 1):
            raise ConfigError(f"diagnose: n must be a positive integer, got {argv[1]!r}")
        n = int(argv[1]) if len(argv) > 1 else 2000
        rows = likelihood_at_truth(argv[0], n)
    except BctoolkitError as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return 1
    for r in rows:
        print(json.dumps(r))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
