"""``bctoolkit export-bag``: an episode of the simulated world (or an HDF5 recording) as a ROS 2
bag (:mod:`bctoolkit.sim.bag_writer`), and the open-loop settings for playing a recording back.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

from bctoolkit.core.config import EpisodeConfig, ScenarioConfig, load_config, validate
from bctoolkit.core.errors import ConfigError

__all__ = ["export_episode_bag", "export_recording_bag", "open_loop_overrides", "OPEN_LOOP"]

#: adapters that play a recording back (their probes are the recorded ones)
OPEN_LOOP = ("rosbag", "replay")


def _task_of_recording(rec: dict, path):
    from bctoolkit.core.task import TaskModel

    text = rec["attrs"].get("scenario_yaml", "")
    if not text:
        raise ConfigError(f"export-bag --recording {path}: the recording has no scenario (its "
                          f"'scenario_yaml' attribute is empty); record it with `bctoolkit run`")
    import yaml

    return TaskModel.from_config(validate(ScenarioConfig, yaml.safe_load(text)))


def export_recording_bag(recording, out, **writer_kwargs) -> Path:
    """Write the HDF5 recording ``recording`` as a bag at ``out`` (its scenario gives the
    hand-eye mount X_TC and the hole height)."""
    from bctoolkit.sim.bag_writer import write_recording_bag
    from bctoolkit.sim.replay import read_recording

    rec = read_recording(recording)
    task = _task_of_recording(rec, recording)
    return write_recording_bag(rec, out, task.X_TC, task.hole_z, **writer_kwargs)


def export_episode_bag(config_path, overrides: list[str] | None, out, episode_out=None,
                       log=None, **writer_kwargs):
    """Run one episode of ``config_path`` (with ``--set`` ``overrides``) in its world with
    recording on, then write the recording as a bag at ``out``. The episode's outputs go to
    ``episode_out`` (default: a temporary directory, removed). Returns (bag path,
    EpisodeResult)."""
    from bctoolkit.experiments.episode import prepare_out_dir, run_episode

    cfg = load_config(EpisodeConfig, config_path, overrides)
    if cfg.scenario.world.kind in OPEN_LOOP:
        raise ConfigError(f"export-bag: scenario.world.kind={cfg.scenario.world.kind} is a "
                          f"recording already; export its file with --recording")
    if Path(out).exists():
        raise ConfigError(f"export-bag --out {out}: exists already; remove it or choose "
                          f"another path")
    tmp = None
    if episode_out is None:
        tmp = Path(tempfile.mkdtemp(prefix="bctoolkit_export_"))
    ep_dir = tmp if tmp is not None else prepare_out_dir(episode_out, flag="--episode-out")
    try:
        res = run_episode(cfg, ep_dir, record=True, figures=False, log=log)
        return export_recording_bag(ep_dir / "recording.h5", out, **writer_kwargs), res
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def open_loop_overrides(cfg: EpisodeConfig) -> list[str]:
    """``--set`` overrides that make an episode on a recording open-loop: the ``recorded``
    policy (the recording's probes in order) and a probe budget of at most their number.
    Empty for a live world or a config that already uses ``recorded``."""
    world = cfg.scenario.world
    if world.kind not in OPEN_LOOP or cfg.policy.kind == "recorded":
        return []
    from bctoolkit.policies.recorded import recorded_actions

    n = len(recorded_actions(world.path))
    out = [f"policy={{kind: recorded, path: {json.dumps(str(world.path))}}}"]
    if cfg.budget.probes > n:
        out.append(f"budget.probes={n}")
    return out
