"""Drive the world with a scripted list of probes from YAML (before/without any estimator) and
write the HDF5 recording (schema in :mod:`bctoolkit.sim.replay`).

YAML (``configs/scripted_probes.yaml``)::

    seed: 0
    scenario: {...}              # a ScenarioConfig; scenario.world is the adapter
    script:
      depth_frames: 1            # depth images from the vision pose first
      probes: [[dx, dy, dθ], ...]  # ProbeActions relative to the probe reference
      insert: ground_truth       # null | ground_truth | [x, y, θ]
      recording: recording.h5    # file name inside out_dir

``run_scripted(config_path, overrides, out_dir)`` writes ``resolved_config.yaml``, the
recording and ``scripted_summary.json`` (one line per action) into ``out_dir`` and returns the
recording's path. A typed error mid-script leaves everything recorded before it on disk.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from pydantic import Field, field_validator

from bctoolkit.core.config import ScenarioConfig, StrictModel, load_config, write_resolved
from bctoolkit.core.errors import ConfigError

__all__ = ["ScriptConfig", "ScriptedConfig", "run_scripted"]


class ScriptConfig(StrictModel):
    depth_frames: int = Field(1, ge=0, description="depth images from the vision pose")
    probes: list[list[float]] = Field(default_factory=list,
                                      description="[[dx, dy, dθ], ...] (m, m, rad)")
    insert: str | list[float] | None = Field(None, description="null | 'ground_truth' | [x, y, θ]")
    recording: str = Field("recording.h5", description="file name of the recording in out_dir")

    @field_validator("probes")
    @classmethod
    def _probes(cls, v):
        for i, a in enumerate(v):
            if len(a) != 3 or not all(np.isfinite(a)):
                raise ValueError(f"probes[{i}]: expected [dx, dy, dtheta] finite (m, m, rad), "
                                 f"got {a}")
        return v

    @field_validator("insert")
    @classmethod
    def _insert(cls, v):
        if isinstance(v, str) and v != "ground_truth":
            raise ValueError(f"expected null, 'ground_truth' or [x, y, theta], got {v!r}")
        if isinstance(v, list) and (len(v) != 3 or not all(np.isfinite(v))):
            raise ValueError(f"expected [x, y, theta] (m, m, rad), got {v}")
        return v


class ScriptedConfig(StrictModel):
    """A scripted world run: scenario + a fixed list of actions."""

    seed: int = 0
    name: str = "scripted"
    scenario: ScenarioConfig = Field(default_factory=ScenarioConfig)
    script: ScriptConfig = Field(default_factory=ScriptConfig)


def run_scripted(config_path, overrides: list[str] | None, out_dir=None) -> Path:
    """Run the script of ``config_path`` (with ``--set`` style ``overrides``); returns the
    path of the HDF5 recording in ``out_dir`` (default ``runs/<name>-<UTC time>``)."""
    from bctoolkit.core.actions import ProbeAction
    from bctoolkit.core.config import build
    from bctoolkit.core.task import TaskModel

    cfg = load_config(ScriptedConfig, config_path, overrides)
    if out_dir is None:
        import datetime as _dt

        stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%d-%H%M%S")
        out_dir = Path("runs") / f"{cfg.name}-{stamp}"
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rec_path = out / cfg.script.recording
    world = cfg.scenario.world.model_dump()
    if "record" not in type(cfg.scenario.world).model_fields:
        raise ConfigError(f"scenario.world: adapter {world['kind']!r} cannot record; use "
                          "drake_iiwa")
    world["record"] = str(rec_path)
    world_cfg = type(cfg.scenario.world).model_validate(world)
    scenario = cfg.scenario.model_copy(update={"world": world_cfg})
    write_resolved(cfg.model_copy(update={"scenario": scenario}), out)
    task = TaskModel.from_config(scenario)
    rng = np.random.default_rng(cfg.seed)
    adapter = build("adapter", scenario.world, scenario, task, rng)
    lines = []
    try:
        for k in range(cfg.script.depth_frames):
            d = adapter.observe_depth()
            lines.append({"event": "depth", "index": k, "valid_fraction": float(d.valid.mean())})
        for a in cfg.script.probes:
            obs = adapter.probe(ProbeAction.from_array(a))
            lines.append({"event": "probe", "action": list(map(float, a)),
                          "stop_reason": obs.stop_reason.value,
                          "stop_z_above_top": float(obs.X_WT[-1, 2, 3] - task.hole_z),
                          "max_force": float(np.max(np.linalg.norm(obs.wrench_S[:, :3], axis=1))),
                          "samples": int(len(obs.t))})
        if cfg.script.insert is not None:
            pose = (adapter.ground_truth() if cfg.script.insert == "ground_truth"
                    else np.asarray(cfg.script.insert))
            r = adapter.insert(pose)
            lines.append({"event": "insert", "pose": pose.tolist(), **r.to_dict()})
    finally:
        adapter.close()
        (out / "scripted_summary.json").write_text("\n".join(json.dumps(x) for x in lines) + "\n")
    return rec_path
