"""Episode recordings (HDF5, h5py) and ``replay``: a :class:`RobotAdapter` that plays one back.

Schema (``schema = "bctoolkit.recording"``, ``schema_version = 1``)::

    /                     attrs: schema, schema_version, created (ISO 8601 UTC),
                                 bctoolkit_version, scenario_yaml (the resolved ScenarioConfig),
                                 n_events
    /ground_truth         (3,) f8: TRUE planar hole pose (x [m], y [m], θ [rad]); only the
                          experiment runner reads it (ReplayAdapter.ground_truth)
    /events/000000 ...    one group per event, in order; attrs: type, index
      type "depth":   depth (H, W) f8 camera-frame z [m] (0 = no return), valid (H, W) bool,
                      X_WC (4, 4) f8 observed camera pose; attrs t [s],
                      intrinsics [width, height, fx, fy, cx, cy], depth_range [near, far]
                      [m] (the camera's working range; absent in older files: the default)
      type "probe":   action (3,) f8 (dx, dy, dθ); t (T,) f8 [s from the start of the dip];
                      wrench_S (T, 6) f8 [f; τ] on the tool in S [N, N·m]; X_WT (T, 4, 4) f8;
                      X_WC (T, 4, 4) f8 (optional); X_TS (4, 4) f8; attrs stop_reason;
                      optional subgroup depth/ laid out as a "depth" event; optional
                      subgroup truth/ (ground truth, never replayed): X_WT (4, 4) true tool
                      pose at the stop, contact_points_W (K, 3), contact_forces_W (K, 3) [N]
                      the true contacts on the peg, contact_cop_W (1|0, 3) their centre
                      of pressure, contact_region_W (K, 3) the contact-surface vertices
      type "insert":  pose (3,) f8 commanded planar pose; attrs success, final_depth [m],
                      max_lateral_force [N], max_force [N], duration [s], reason
      type "error":   attrs what, message (a failed action; the events before it are intact)

Every event is flushed to disk as it is written, so a crash or a typed error mid-episode
loses nothing recorded before it. Arrays are stored in float64, so a replay returns
observations identical to the recorded ones.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.config import PluginConfig
from bctoolkit.core.errors import ConfigError, NotAvailableError, ObservationError
from bctoolkit.core.interfaces import RobotAdapter
from bctoolkit.core.registry import register

__all__ = ["Recorder", "read_recording", "ReplayAdapter", "SCHEMA", "SCHEMA_VERSION",
           "check_same_task", "first_unused_match"]

SCHEMA = "bctoolkit.recording"
SCHEMA_VERSION = 1


def _scenario_yaml(scenario) -> str:
    if scenario is None:
        return ""
    from bctoolkit.core.config import dump_yaml

    return dump_yaml(scenario)


class Recorder:
    """Append-only HDF5 episode writer (see the module docstring for the schema)."""

    def __init__(self, path, scenario=None, ground_truth=None):
        import h5py

        from bctoolkit import __version__ as version

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.f = h5py.File(self.path, "w")
        a = self.f.attrs
        a["schema"] = SCHEMA
        a["schema_version"] = SCHEMA_VERSION
        a["created"] = _dt.datetime.now(_dt.UTC).isoformat()
        a["bctoolkit_version"] = str(version)
        a["scenario_yaml"] = _scenario_yaml(scenario)
        a["n_events"] = 0
        if ground_truth is not None:
            self.f.create_dataset("ground_truth", data=np.asarray(ground_truth, dtype=np.float64))
        self.events = self.f.create_group("events")
        self.n = 0
        self.f.flush()

    def _new(self, kind: str):
        g = self.events.create_group(f"{self.n:06d}")
        g.attrs["type"] = kind
        g.attrs["index"] = self.n
        self.n += 1
        self.f.attrs["n_events"] = self.n
        return g

    @staticmethod
    def _write_depth(g, obs) -> None:
        K = obs.intrinsics
        g.create_dataset("depth", data=np.asarray(obs.depth, dtype=np.float64), compression="gzip")
        g.create_dataset("valid", data=np.asarray(obs.valid, dtype=bool), compression="gzip")
        g.create_dataset("X_WC", data=np.asarray(obs.X_WC, dtype=np.float64))
        g.attrs["t"] = float(obs.t)
        g.attrs["intrinsics"] = np.array([K.width, K.height, K.fx, K.fy, K.cx, K.cy],
                                         dtype=np.float64)
        g.attrs["depth_range"] = np.array([K.near, K.far], dtype=np.float64)

    def add_depth(self, obs) -> None:
        self._write_depth(self._new("depth"), obs)
        self.f.flush()

    def add_probe(self, obs, truth: dict | None = None) -> None:
        g = self._new("probe")
        g.create_dataset("action", data=obs.action.as_array())
        g.create_dataset("t", data=np.asarray(obs.t, dtype=np.float64))
        g.create_dataset("wrench_S", data=np.asarray(obs.wrench_S, dtype=np.float64))
        g.create_dataset("X_WT", data=np.asarray(obs.X_WT, dtype=np.float64))
        if obs.X_WC is not None:
            g.create_dataset("X_WC", data=np.asarray(obs.X_WC, dtype=np.float64))
        g.create_dataset("X_TS", data=np.asarray(obs.X_TS, dtype=np.float64))
        g.attrs["stop_reason"] = obs.stop_reason.value
        if obs.depth is not None:
            self._write_depth(g.create_group("depth"), obs.depth)
        if truth is not None:
            tg = g.create_group("truth")
            for k, val in truth.items():
                tg.create_dataset(k, data=np.asarray(val, dtype=np.float64))
        self.f.flush()

    def add_insert(self, pose, result) -> None:
        g = self._new("insert")
        g.create_dataset("pose", data=np.asarray(pose, dtype=np.float64))
        for k, v in result.to_dict().items():
            g.attrs[k] = v
        self.f.flush()

    def add_error(self, what: str, message: str) -> None:
        g = self._new("error")
        g.attrs["what"] = what
        g.attrs["message"] = message
        self.f.flush()

    def close(self) -> None:
        if self.f:
            self.f.flush()
            self.f.close()
            self.f = None


def _read_depth(g):
    from bctoolkit.core.observations import (
        DEPTH_FAR,
        DEPTH_NEAR,
        CameraIntrinsics,
        DepthObservation,
    )

    w, h, fx, fy, cx, cy = np.asarray(g.attrs["intrinsics"], dtype=np.float64)
    near_far = g.attrs.get("depth_range", (DEPTH_NEAR, DEPTH_FAR))  # absent before 2026-12
    K = CameraIntrinsics(int(w), int(h), fx, fy, cx, cy, *map(float, near_far))
    return DepthObservation(g["depth"][()], K, g["X_WC"][()], g["valid"][()], float(g.attrs["t"]))


_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_RERECORD = "record it again (world.record=<file.h5>, or `bctoolkit run` with recording on)"


def _unreadable(p: Path, err: BaseException) -> str:
    """What is wrong with a recording file h5py cannot read (empty, not HDF5, truncated)."""
    size = p.stat().st_size
    with p.open("rb") as fh:
        head = fh.read(len(_HDF5_SIGNATURE))
    if size == 0:
        why = "the file is empty (0 bytes)"
    elif head != _HDF5_SIGNATURE:
        why = "it is not an HDF5 file (no HDF5 signature)"
    else:
        first = (str(err).splitlines() or [type(err).__name__])[0]
        why = f"the HDF5 file is truncated or corrupt ({size} bytes; h5py: {first})"
    return f"recording {str(p)!r} cannot be read: {why}; {_RERECORD}"


def read_recording(path) -> dict:
    """Load a recording: ``{"attrs": {...}, "ground_truth": (3,) or None, "events":
    [(type, payload), ...]}`` with payloads DepthObservation, ContactObservation,
    (pose, InsertionResult) or {"what", "message"}. An empty, truncated or non-HDF5 file, or
    one that breaks the schema, is a ConfigError naming the file."""
    import h5py

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"replay.path: recording {str(p)!r} does not exist; record one with "
                          f"world.record=<file.h5> or `bctoolkit run configs/scripted_probes.yaml`")
    try:
        f = h5py.File(p, "r")
    except (OSError, RuntimeError, ValueError) as e:
        raise ConfigError(f"replay.path: {_unreadable(p, e)}") from None
    try:
        with f:
            return _read_open(f, p)
    except (ConfigError, ObservationError) as e:
        msg = str(e)
        raise type(e)(msg if str(p) in msg else f"replay.path: {p}: {msg}") from None
    except (KeyError, OSError, RuntimeError, ValueError, TypeError, IndexError) as e:
        if isinstance(e, (KeyError, TypeError, IndexError)):
            raise ConfigError(f"replay.path: {p} does not follow the {SCHEMA} schema "
                              f"v{SCHEMA_VERSION} ({type(e).__name__}: {e}); "
                              f"{_RERECORD}") from None
        raise ConfigError(f"replay.path: {_unreadable(p, e)}") from None


def _read_open(f, p: Path) -> dict:
    """The events of an open recording (see :func:`read_recording`)."""
    from bctoolkit.core.actions import ProbeAction
    from bctoolkit.core.observations import ContactObservation, StopReason
    from bctoolkit.metrics.insertion import InsertionResult

    attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    if attrs.get("schema") != SCHEMA:
        raise ConfigError(f"replay.path: {p} is not a bctoolkit recording (schema "
                          f"{attrs.get('schema')!r})")
    gt = f["ground_truth"][()] if "ground_truth" in f else None
    events = []
    for name in sorted(f["events"]):
        g = f["events"][name]
        kind = g.attrs["type"]
        if kind == "depth":
            events.append(("depth", _read_depth(g)))
        elif kind == "probe":
            depth = _read_depth(g["depth"]) if "depth" in g else None
            obs = ContactObservation(
                g["t"][()], g["wrench_S"][()], g["X_WT"][()],
                StopReason(g.attrs["stop_reason"]), ProbeAction.from_array(g["action"][()]),
                g["X_WC"][()] if "X_WC" in g else None, g["X_TS"][()], depth)
            events.append(("probe", obs))
        elif kind == "insert":
            a = g.attrs
            res = InsertionResult(bool(a["success"]), float(a["final_depth"]),
                                  float(a["max_lateral_force"]), float(a["max_force"]),
                                  float(a["duration"]), str(a["reason"]))
            events.append(("insert", (g["pose"][()], res)))
        else:
            events.append(("error", {"what": str(g.attrs["what"]),
                                     "message": str(g.attrs["message"])}))
    return {"attrs": attrs, "ground_truth": gt, "events": events}


class ReplayConfig(PluginConfig):
    """Replay a recorded episode: depth frames in recorded order; a probe or insertion is
    answered with the first unused recorded one whose action/pose matches within ``atol``."""

    kind: Literal["replay"] = "replay"
    path: str = Field(..., description="HDF5 recording (see bctoolkit.sim.replay)")
    atol: float = Field(1e-9, ge=0, description="action/pose match tolerance")
    cycle_depth: bool = Field(False, description="restart the depth frames when they run out")
    check_scenario: bool = Field(True, description="refuse a scenario whose task (geometry, "
                                 "bounds, camera, probe) differs from the recorded one")


@register("adapter", "replay")
class ReplayAdapter(RobotAdapter):
    """Replays a recorded episode through the RobotAdapter interface (recorded actions only)."""

    Config = ReplayConfig

    def __init__(self, cfg: ReplayConfig, scenario=None, task=None, rng=None):
        self.cfg = cfg
        rec = read_recording(cfg.path)
        self.attrs = rec["attrs"]
        self._gt = rec["ground_truth"]
        self.depths = [p for k, p in rec["events"] if k == "depth"]
        self.probes = [p for k, p in rec["events"] if k == "probe"]
        self.inserts = [p for k, p in rec["events"] if k == "insert"]
        if cfg.check_scenario and scenario is not None and self.attrs.get("scenario_yaml"):
            check_same_task(self.attrs["scenario_yaml"], scenario, cfg.path)
        self._next_depth = 0
        self._used_probes: set[int] = set()
        self._used_inserts: set[int] = set()

    @property
    def recorded_actions(self) -> list:
        return [o.action for o in self.probes]

    def observe_depth(self):
        if self._next_depth >= len(self.depths):
            if self.cfg.cycle_depth and self.depths:
                self._next_depth = 0
            else:
                raise NotAvailableError(
                    f"replay: all {len(self.depths)} recorded depth frames were used; set "
                    f"replay.cycle_depth=true or ask for fewer vision frames")
        obs = self.depths[self._next_depth]
        self._next_depth += 1
        return obs

    def probe(self, action):
        i = first_unused_match([o.action.as_array() for o in self.probes], action.as_array(),
                               self._used_probes, self.cfg.atol)
        if i is not None:
            return self.probes[i]
        raise NotAvailableError(
            f"replay: no unused recorded probe matches {action}; recorded actions: "
            f"{[tuple(np.round(o.action.as_array(), 6)) for o in self.probes]}. A replay can only "
            f"answer the actions that were recorded (use a policy that picks them)")

    def insert(self, pose):
        x = np.asarray(pose, dtype=np.float64).reshape(3)
        i = first_unused_match([p for p, _ in self.inserts], x, self._used_inserts, self.cfg.atol)
        if i is not None:
            return self.inserts[i][1]
        raise NotAvailableError(
            f"replay: no recorded insertion at pose {x.tolist()}; recorded: "
            f"{[p.tolist() for p, _ in self.inserts]}")

    def ground_truth(self) -> np.ndarray:
        if self._gt is None:
            raise NotAvailableError("replay: the recording holds no ground truth")
        return np.asarray(self._gt, dtype=np.float64).copy()


TASK_KEYS = ("geometry", "bounds", "camera", "probe")


def check_same_task(recorded_yaml: str, scenario, path, owner: str = "replay") -> None:
    """The estimator's task must be the one the recording was made with (the world section
    and the true hole pose may differ: they are not part of what the estimator knows);
    ``owner``: the adapter's config section, for the message."""
    import yaml

    rec = yaml.safe_load(recorded_yaml) or {}
    now = yaml.safe_load(_scenario_yaml(scenario)) or {}
    diff = [k for k in TASK_KEYS if k in rec and rec[k] != now.get(k)]
    if diff:
        raise ConfigError(
            f"{owner}.path: {path} was recorded with a different scenario.{'/'.join(diff)} "
            f"(recorded: {{{', '.join(f'{k}: {rec[k]}' for k in diff)}}}); use the recorded "
            f"scenario (its YAML is in the recording) or set {owner}.check_scenario=false")


def first_unused_match(recorded: list, x: np.ndarray, used: set, atol: float) -> int | None:
    """Index of the first unused recorded (dx, dy, dθ) within ``atol`` of ``x`` per component
    (yaw wrapped), marked used; None if there is none (the recording adapters' lookup)."""
    for i, r in enumerate(recorded):
        d = np.abs(np.asarray(r, dtype=np.float64) - x)
        d[2] = abs((r[2] - x[2] + np.pi) % (2 * np.pi) - np.pi)
        if i not in used and np.all(d <= atol):
            used.add(i)
            return i
    return None
