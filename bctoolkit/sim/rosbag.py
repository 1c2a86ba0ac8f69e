"""``rosbag``: a :class:`RobotAdapter` that plays back a ROS 2 bag (MCAP or sqlite3 storage),
read with the pure-Python ``rosbags`` library (no ROS install).

Topics (names and frames set in :class:`BagTopics` / :class:`BagFrames`; standard types)::

    depth         sensor_msgs/msg/Image        16UC1 [mm] or 32FC1/64FC1 [m], camera-frame z;
                                               header.stamp = exposure time
    camera_info   sensor_msgs/msg/CameraInfo   k = [fx 0 cx; 0 fy cy; 0 0 1], width, height
    wrench        geometry_msgs/msg/WrenchStamped  [f; τ] on the tool, in the sensor frame S
                                               (header.frame_id = frames.sensor) [N, N·m]
    tf            tf2_msgs/msg/TFMessage       frames.world -> ... -> frames.tool (the peg tip
                                               T), stamped at each F/T sample and image
    joint_states  sensor_msgs/msg/JointState   instead of tf (``tool_pose: joint_states``):
                                               the iiwa14's joints; W -> flange by its
                                               kinematics, flange -> T on tf_static
    tf_static     tf2_msgs/msg/TFMessage       frames.tool -> frames.sensor (X_TS) and
                                               frames.tool -> frames.camera (hand-eye X_TC)
    probe         std_msgs/msg/String          one per guarded probe (the probe marker below)
    ground_truth  geometry_msgs/msg/PoseStamped  optional: the TRUE hole frame O in W (scoring
                                               only; a real bag may use scenario.hole_pose)
    scenario      std_msgs/msg/String          optional: the scenario YAML the bag was made in
    insert        std_msgs/msg/String          optional: JSON {"pose": [x, y, θ], "result":
                                               {...InsertionResult fields}} of an insertion

Probe marker: ``data`` is a JSON object ``{"action": [dx, dy, dθ], "start": ns, "stop": ns,
"stop_reason": "force_threshold" | "max_displacement", "depth_stamp": ns (optional)}``:
the probe's planar offset a (m, m, rad, relative to the task's probe reference X_WR), the
stamps [ns, the header clock] of the descent's start (t = 0) and of its stop sample, why it
stopped, and the stamp of a depth image taken at its end. The probe's series are the wrench
samples with stamps in [start, stop], each with the tool pose from tf at its stamp (the latest
tf sample at or before it, at most ``tf_tolerance`` older). Vision frames are the depth images
stamped before the first probe's start, in order.

Playback is open-loop: a recording can only answer the probes it made. ``probe(a)`` returns
the first unused recorded probe whose action matches ``a``; :attr:`recorded_actions` lists
them, and the ``recorded`` policy replays them in order (``bctoolkit run`` selects it for a
recording). Bad bags give one typed error each, naming the topic and the fix: a missing topic
or wrong message type (ConfigError), a non-depth image encoding, stamps that go back in time,
a probe without wrench samples (ObservationError).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.config import PluginConfig, StrictModel
from bctoolkit.core.errors import ConfigError, NotAvailableError, ObservationError
from bctoolkit.core.interfaces import RobotAdapter
from bctoolkit.core.observations import DEPTH_ENCODINGS
from bctoolkit.core.registry import register
from bctoolkit.sim.replay import check_same_task, first_unused_match

__all__ = ["BagTopics", "BagFrames", "RosbagConfig", "RosbagAdapter", "BagRecording", "read_bag",
           "MSGTYPES", "X_of_transform", "transform_of_X", "ns_of_stamp", "stamp_parts",
           "is_bag", "bag_actions", "iiwa_flange_poses", "IIWA_JOINTS"]

#: the message type of each topic role
MSGTYPES = {"depth": "sensor_msgs/msg/Image", "camera_info": "sensor_msgs/msg/CameraInfo",
            "wrench": "geometry_msgs/msg/WrenchStamped", "tf": "tf2_msgs/msg/TFMessage",
            "tf_static": "tf2_msgs/msg/TFMessage", "probe": "std_msgs/msg/String",
            "ground_truth": "geometry_msgs/msg/PoseStamped", "scenario": "std_msgs/msg/String",
            "insert": "std_msgs/msg/String", "joint_states": "sensor_msgs/msg/JointState"}
#: roles a bag must have, by ``tool_pose`` source (and depth, camera_info unless
#: ``topics.depth`` is null)
REQUIRED = {"tf": ("wrench", "tf", "probe"), "joint_states": ("wrench", "joint_states", "probe")}
IIWA_JOINTS = [f"iiwa_joint_{i}" for i in range(1, 8)]


class BagTopics(StrictModel):
    """Topic names of the recording (one per role; see the module docstring)."""

    depth: str | None = Field("/camera/depth/image_raw", description="sensor_msgs/Image depth "
                              "(16UC1 mm, 32FC1 m); null: a contact-only bag")
    camera_info: str = Field("/camera/depth/camera_info", description="sensor_msgs/CameraInfo")
    wrench: str = Field("/ft_sensor/wrench", description="geometry_msgs/WrenchStamped, frame S")
    tf: str = Field("/tf", description="tf2_msgs/TFMessage (dynamic transforms)")
    tf_static: str = Field("/tf_static", description="tf2_msgs/TFMessage (fixed transforms)")
    probe: str = Field("/bctoolkit/probe", description="std_msgs/String probe markers (JSON)")
    ground_truth: str = Field("/bctoolkit/ground_truth",
                              description="geometry_msgs/PoseStamped true hole pose (optional)")
    scenario: str = Field("/bctoolkit/scenario", description="std_msgs/String scenario YAML "
                          "(optional)")
    insert: str = Field("/bctoolkit/insert", description="std_msgs/String insertion JSON "
                        "(optional)")
    joint_states: str = Field("/joint_states", description="sensor_msgs/JointState of the "
                              "iiwa (read when tool_pose = joint_states)")


class BagFrames(StrictModel):
    """tf frame names: world W, tool T (peg tip), F/T sensor S, depth camera C (optical)."""

    world: str = Field("world", description="world frame W (z up, table top at z = 0)")
    tool: str = Field("peg_tip", description="tool frame T: peg tip centre, z along the peg")
    sensor: str = Field("ft_sensor", description="F/T sensor frame S (the wrench's frame_id)")
    camera: str = Field("camera_depth_optical_frame",
                        description="depth camera optical frame C (z forward, x right, y down)")
    flange: str = Field("iiwa_flange", description="the iiwa's flange F (tool_pose = "
                        "joint_states: W -> F by kinematics, F -> T on /tf_static)")


class RosbagConfig(PluginConfig):
    """Play back a ROS 2 bag: depth, wrench, tf and probe markers (see bctoolkit.sim.rosbag)."""

    kind: Literal["rosbag"] = "rosbag"
    path: str = Field(..., description="bag directory (metadata.yaml + .mcap/.db3) or .mcap file")
    topics: BagTopics = Field(default_factory=BagTopics)
    frames: BagFrames = Field(default_factory=BagFrames)
    tf_tolerance: float = Field(0.005, ge=0, description="s: largest age of the tf (or "
                                "joint state) sample used for a wrench sample or image")
    tool_pose: Literal["tf", "joint_states"] = Field(
        "tf", description="tool pose source: tf (world -> tool), or joint_states through the "
        "iiwa14's kinematics (base at W's origin) to frames.flange")
    joint_names: list[str] = Field(default_factory=lambda: list(IIWA_JOINTS),
                                   description="JointState names of iiwa joints 1-7, in order")
    atol: float = Field(1e-9, ge=0, description="action/pose match tolerance")
    check_scenario: bool = Field(True, description="refuse a scenario whose task differs from "
                                 "the bag's scenario topic (when it has one)")


# ----------------------------------------------------------------------------- conversions
def ns_of_stamp(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def stamp_parts(ns: int) -> tuple[int, int]:
    """Integer nanoseconds -> (sec, nanosec)."""
    return int(ns) // 1_000_000_000, int(ns) % 1_000_000_000


def X_of_transform(translation, rotation) -> np.ndarray:  # noqa: N802 - monogram notation
    """geometry_msgs Vector3 + Quaternion -> (4, 4) homogeneous transform."""
    from scipy.spatial.transform import Rotation

    X = np.eye(4)
    X[:3, :3] = Rotation.from_quat([rotation.x, rotation.y, rotation.z, rotation.w]).as_matrix()
    X[:3, 3] = [translation.x, translation.y, translation.z]
    return X


def transform_of_X(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: N802
    """(4, 4) -> translation (3,) and quaternion (x, y, z, w) (4,)."""
    from scipy.spatial.transform import Rotation

    return np.asarray(X[:3, 3], float), Rotation.from_matrix(X[:3, :3]).as_quat()


def is_bag(path) -> bool:
    """Whether ``path`` is a ROS 2 bag (a directory with metadata.yaml, or an .mcap/.db3)."""
    p = Path(path)
    return (p.is_dir() and (p / "metadata.yaml").is_file()) or p.suffix in (".mcap", ".db3")


# ----------------------------------------------------------------------------- reading
@dataclass
class BagRecording:
    """A bag's observation stream: vision depth frames, probes, insertions, truth."""

    depths: list = field(default_factory=list)
    probes: list = field(default_factory=list)
    inserts: list = field(default_factory=list)
    ground_truth: np.ndarray | None = None
    scenario_yaml: str = ""


@dataclass
class _Messages:
    """Deserialised messages per role, in bag order: [(stamp_ns, msg), ...]."""

    by_role: dict

    def get(self, role: str) -> list:
        return self.by_role.get(role, [])


def _open_reader(path: Path):
    from rosbags.highlevel import AnyReader, AnyReaderError

    if not path.exists():
        raise ConfigError(f"rosbag.path: {str(path)!r} does not exist; export one with "
                          f"`bctoolkit export-bag configs/episode.yaml --out <dir>` or record "
                          f"the topics listed in configs/README.md")
    target = path.parent if path.suffix in (".mcap", ".db3") and (
        path.parent / "metadata.yaml").is_file() else path
    try:
        reader = AnyReader([target])
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as e:
        raise ConfigError(f"rosbag.path: {str(path)!r} is not a readable ROS 2 bag "
                          f"({type(e).__name__}: {e}); give the bag directory (with "
                          f"metadata.yaml) or an .mcap file") from None
    return reader


def _check_connections(reader, topics: BagTopics, path, required=REQUIRED["tf"]) -> dict:
    """role -> topic for the roles present; ConfigError for a missing ``required`` topic or a
    topic of the wrong message type."""
    have = {c.topic: c.msgtype for c in reader.connections}
    roles = {}
    for role, name in topics.model_dump().items():
        if name is None:
            continue
        if name not in have:
            if role in required or role in ("depth", "camera_info") and topics.depth:
                raise ConfigError(
                    f"rosbag.topics.{role}: topic {name!r} ({MSGTYPES[role]}) is not in "
                    f"{path}; the bag has {sorted(have)}; record it, or set "
                    f"rosbag.topics.{role} to the topic that carries it")
            continue
        if have[name] != MSGTYPES[role]:
            raise ConfigError(
                f"rosbag.topics.{role}: topic {name!r} in {path} is {have[name]}, expected "
                f"{MSGTYPES[role]}; set rosbag.topics.{role} to a {MSGTYPES[role]} topic")
        roles[role] = name
    return roles


def _load_messages(reader, roles: dict) -> _Messages:
    role_of = {t: r for r, t in roles.items()}
    conns = [c for c in reader.connections if c.topic in role_of]
    out: dict = {r: [] for r in roles}
    for conn, t_log, raw in reader.messages(connections=conns):
        out[role_of[conn.topic]].append((int(t_log), reader.deserialize(raw, conn.msgtype)))
    return _Messages(out)


def _check_monotonic(topic: str, stamps: np.ndarray, what: str = "header.stamp") -> None:
    """ObservationError unless ``stamps`` never go back in time."""
    if stamps.size > 1 and np.any(np.diff(stamps) < 0):
        i = int(np.argmax(np.diff(stamps) < 0))
        raise ObservationError(
            f"rosbag: topic {topic!r}: {what} goes back in time at message {i + 1} "
            f"({stamps[i]} ns -> {stamps[i + 1]} ns); stamps must not decrease: stamp every "
            f"message with the sensor's clock at acquisition (not the receive time of a "
            f"re-ordered stream), or re-sort the bag by header stamp")


class _TfTree:
    """tf edges parent -> child: fixed ones and stamped series (zero-order hold)."""

    def __init__(self, tolerance_ns: int):
        self.static: dict[str, tuple[str, np.ndarray]] = {}
        self.series: dict[str, tuple[str, list, list]] = {}
        self.tol = int(tolerance_ns)

    def add(self, msgs: list, topic: str, static: bool) -> None:
        for _, m in msgs:
            for tr in m.transforms:
                X = X_of_transform(tr.transform.translation, tr.transform.rotation)
                parent, child = tr.header.frame_id.lstrip("/"), tr.child_frame_id.lstrip("/")
                if static:
                    self.static[child] = (parent, X)
                else:
                    s = self.series.setdefault(child, (parent, [], []))
                    s[1].append(ns_of_stamp(tr.header.stamp))
                    s[2].append(X)
        if not static:
            for child, (_, st, _) in self.series.items():
                _check_monotonic(topic, np.asarray(st), f"the stamp of {child!r}")

    def edge(self, child: str, ns: int, topic: str) -> tuple[str, np.ndarray]:
        if child in self.static:
            return self.static[child]
        parent, st, Xs = self.series[child]
        i = int(np.searchsorted(np.asarray(st), ns, side="right")) - 1
        if i < 0 or ns - st[i] > self.tol:
            raise ObservationError(
                f"rosbag: topic {topic!r}: no transform of {child!r} at or up to "
                f"{self.tol * 1e-9:g} s before stamp {ns} ns; publish tf at the F/T and image "
                f"rates, or raise rosbag.tf_tolerance")
        return parent, Xs[i]

    def lookup(self, base: str, frame: str, ns: int, topic: str) -> np.ndarray:
        """X_base,frame (4, 4) at ``ns`` through the chain of parents of ``frame``."""
        X, f, seen = np.eye(4), frame, set()
        while f != base:
            if f not in self.static and f not in self.series or f in seen:
                raise ObservationError(
                    f"rosbag: topic {topic!r}: frame {frame!r} has no transform chain to "
                    f"{base!r} (stuck at {f!r}); publish {base!r} -> ... -> {frame!r} on /tf "
                    f"(fixed ones on /tf_static), or set rosbag.frames")
            seen.add(f)
            parent, X_pf = self.edge(f, ns, topic)
            X, f = X_pf @ X, parent
        return X

    def has(self, frame: str) -> bool:
        return frame in self.static or frame in self.series


def _check_encoding(topic: str, found: set) -> None:
    """ObservationError for an image encoding that is not a depth encoding."""
    bad = sorted(found - set(DEPTH_ENCODINGS))
    if bad:
        raise ObservationError(
            f"rosbag: topic {topic!r}: image encoding {bad[0]!r} is not a depth encoding; "
            f"expected 16UC1 (uint16 millimetres) or 32FC1 (float32 metres) per REP 118; "
            f"record the depth stream (not colour or infrared), or set rosbag.topics.depth")


def _depth_pixels(msg, topic: str) -> tuple[np.ndarray, str]:
    """sensor_msgs/Image -> (H, W) array in the encoding's dtype, and the encoding."""
    enc = str(msg.encoding)
    _check_encoding(topic, {enc})
    dtype = np.dtype(DEPTH_ENCODINGS[enc][0])
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.asarray(msg.data, dtype=np.uint8)
    if step < w * dtype.itemsize or data.size != h * step:
        raise ObservationError(
            f"rosbag: topic {topic!r}: image of {w}x{h} {enc} has step {step} and {data.size} "
            f"bytes (need step >= {w * dtype.itemsize} and height·step bytes); the image "
            f"message is truncated or mislabelled")
    order = dtype.newbyteorder(">" if msg.is_bigendian else "<")
    rows = data.reshape(h, step)[:, : w * dtype.itemsize].copy()
    return rows.view(order).reshape(h, w).astype(dtype), enc


def _intrinsics(info_msgs: list, ns: int, shape: tuple, near: float, far: float, topic: str):
    """CameraIntrinsics of the latest CameraInfo at or before ``ns`` (else the first)."""
    from bctoolkit.core.observations import CameraIntrinsics

    if not info_msgs:
        raise ConfigError(f"rosbag.topics.camera_info: topic {topic!r} has no messages; record "
                          f"the depth camera's sensor_msgs/CameraInfo")
    stamps = [ns_of_stamp(m.header.stamp) for _, m in info_msgs]
    i = max(0, int(np.searchsorted(stamps, ns, side="right")) - 1)
    m = info_msgs[i][1]
    if (int(m.height), int(m.width)) != shape:
        raise ObservationError(
            f"rosbag: topic {topic!r}: CameraInfo is {m.width}x{m.height} but the depth image "
            f"is {shape[1]}x{shape[0]}; record the depth camera's own camera_info")
    k = np.asarray(m.k, dtype=np.float64)
    return CameraIntrinsics(int(m.width), int(m.height), k[0], k[4], k[2], k[5], near, far)


def _marker(i: int, data: str, topic: str) -> dict:
    """Validated probe marker ``i`` (see the module docstring)."""
    from bctoolkit.core.observations import StopReason

    fix = ("publish one std_msgs/String per probe with JSON {\"action\": [dx, dy, dtheta], "
           "\"start\": ns, \"stop\": ns, \"stop_reason\": \"force_threshold\"|"
           "\"max_displacement\"}")
    try:
        m = json.loads(data)
        a = np.asarray(m["action"], dtype=np.float64)
        start, stop = int(m["start"]), int(m["stop"])
        reason = StopReason(m["stop_reason"])
        depth_stamp = m.get("depth_stamp")
        depth_stamp = None if depth_stamp is None else int(depth_stamp)
    except (ValueError, KeyError, TypeError) as e:
        raise ObservationError(f"rosbag: topic {topic!r}: probe marker {i} is not valid "
                               f"({type(e).__name__}: {e}); {fix}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)) or stop < start:
        raise ObservationError(f"rosbag: topic {topic!r}: probe marker {i} has action {a} and "
                               f"start {start} > stop {stop} or a non-finite action; {fix}")
    return {"action": a, "start": start, "stop": stop, "stop_reason": reason,
            "depth_stamp": depth_stamp}


class _BagStreams:
    """The decoded streams of one bag, for assembling observations."""

    def __init__(self, msgs: _Messages, cfg: RosbagConfig, near: float, far: float):
        self.cfg, self.topics, self.frames = cfg, cfg.topics, cfg.frames
        self.near, self.far = near, far
        self.tf = _TfTree(round(cfg.tf_tolerance * 1e9))
        self.tf.add(msgs.get("tf_static"), self.topics.tf_static, static=True)
        self.tf.add(msgs.get("tf"), self.topics.tf, static=False)
        if cfg.tool_pose == "joint_states":
            self.tf.series[self.frames.flange] = (self.frames.world, *_flange_series(
                msgs.get("joint_states"), cfg.joint_names, self.topics.joint_states))
        self.info = msgs.get("camera_info")
        self.images = msgs.get("depth")
        wr = msgs.get("wrench")
        self.w_ns = np.array([ns_of_stamp(m.header.stamp) for _, m in wr], dtype=np.int64)
        self.w = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                            m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z]
                           for _, m in wr], dtype=np.float64).reshape(-1, 6)
        _check_monotonic(self.topics.wrench, self.w_ns)
        _check_frame(self.topics.wrench, {m.header.frame_id for _, m in wr}, self.frames.sensor,
                     "sensor")
        if self.images:
            img_ns = np.array([ns_of_stamp(m.header.stamp) for _, m in self.images])
            _check_monotonic(self.topics.depth, img_ns)
            _check_frame(self.topics.depth, {m.header.frame_id for _, m in self.images},
                         self.frames.camera, "camera")
            _check_encoding(self.topics.depth, {str(m.encoding) for _, m in self.images})
        self.markers = [_marker(i, m.data, self.topics.probe)
                        for i, (_, m) in enumerate(msgs.get("probe"))]
        _check_monotonic(self.topics.probe, np.array([m["start"] for m in self.markers]),
                         "the probe start stamp")
        firsts = [int(self.w_ns[0])] if self.w_ns.size else []
        firsts += [ns_of_stamp(self.images[0][1].header.stamp)] if self.images else []
        self.origin = min(firsts, default=0)  # depth frames' t [s] counts from here

    def depth(self, msg):
        """DepthObservation of one Image message (camera pose from tf at its stamp)."""
        from bctoolkit.core.observations import DepthObservation

        ns = ns_of_stamp(msg.header.stamp)
        img, enc = _depth_pixels(msg, self.topics.depth)
        K = _intrinsics(self.info, ns, img.shape, self.near, self.far, self.topics.camera_info)
        X_WC = self.tf.lookup(self.frames.world, self.frames.camera, ns, self.topics.tf)
        return DepthObservation.from_raw(img, K, X_WC, (ns - self.origin) * 1e-9, encoding=enc)

    def probe(self, i: int, mk: dict, depth_at: dict):
        """ContactObservation of probe marker ``i``: the wrench samples in [start, stop]."""
        from bctoolkit.core.actions import ProbeAction
        from bctoolkit.core.observations import ContactObservation

        sel = (self.w_ns >= mk["start"]) & (self.w_ns <= mk["stop"])
        if not np.any(sel):
            raise ObservationError(
                f"rosbag: probe {i} ({self.topics.probe!r}, stamps {mk['start']}..{mk['stop']} "
                f"ns) has no wrench samples on {self.topics.wrench!r}; record the F/T stream "
                f"during the probe, or fix the marker's start/stop (same clock as the header "
                f"stamps)")
        ns = self.w_ns[sel]
        fr, top = self.frames, self.topics.tf
        X_WT = np.stack([self.tf.lookup(fr.world, fr.tool, int(n), top) for n in ns])
        X_TS = self.tf.lookup(fr.tool, fr.sensor, int(ns[-1]), top)
        X_WC = None
        if self.tf.has(fr.camera):
            X_WC = X_WT @ self.tf.lookup(fr.tool, fr.camera, int(ns[-1]), top)
        depth = None
        if mk["depth_stamp"] is not None:
            if mk["depth_stamp"] not in depth_at:
                raise ObservationError(
                    f"rosbag: probe {i} ({self.topics.probe!r}) names depth_stamp "
                    f"{mk['depth_stamp']} but {self.topics.depth!r} has no image stamped so; "
                    f"drop depth_stamp or record that image")
            depth = self.depth(depth_at[mk["depth_stamp"]])
        return ContactObservation((ns - mk["start"]) * 1e-9, self.w[sel], X_WT,
                                  mk["stop_reason"], ProbeAction.from_array(mk["action"]),
                                  X_WC, X_TS, depth)


def iiwa_flange_poses(Q: np.ndarray) -> np.ndarray:
    """Flange poses X_WF (N, 4, 4) of iiwa14 joint angles Q (N, 7) [rad], base at W's origin
    (the world's model, bctoolkit/sim/iiwa/models/iiwa14.sdf)."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from bctoolkit.sim.robot_model import MODEL_SDF

    plant = MultibodyPlant(0.0)
    arm = Parser(plant).AddModels(str(MODEL_SDF))[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", arm))
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    F = plant.GetFrameByName("iiwa_flange", arm)
    out = np.empty((len(Q), 4, 4))
    for i, q in enumerate(Q):
        plant.SetPositions(ctx, arm, q)
        out[i] = plant.CalcRelativeTransform(ctx, plant.world_frame(), F).GetAsMatrix4()
    return out


def _flange_series(msgs: list, names: list[str], topic: str) -> tuple[list, list]:
    """(stamps [ns], X_WF) of the JointState messages through the iiwa's kinematics."""
    stamps, Q = [], []
    for i, (_, m) in enumerate(msgs):
        have = list(m.name)
        missing = [n for n in names if n not in have]
        if missing or len(m.position) != len(have):
            raise ObservationError(
                f"rosbag: topic {topic!r}: joint state {i} lacks {missing or 'positions'} "
                f"(has {have}); set rosbag.joint_names to the iiwa's 7 joint names in order")
        pos = np.asarray(m.position, dtype=np.float64)
        Q.append([pos[have.index(n)] for n in names])
        stamps.append(ns_of_stamp(m.header.stamp))
    _check_monotonic(topic, np.asarray(stamps, dtype=np.int64))
    if not np.all(np.isfinite(Q)):
        raise ObservationError(f"rosbag: topic {topic!r}: non-finite joint positions; drop "
                               f"those samples")
    return stamps, list(iiwa_flange_poses(np.asarray(Q, dtype=np.float64).reshape(-1, 7)))


def _check_frame(topic: str, found: set, want: str, role: str) -> None:
    """ObservationError when a topic's header.frame_id is not the configured frame."""
    bad = sorted(f for f in found if f and f.lstrip("/") != want)
    if bad:
        raise ObservationError(
            f"rosbag: topic {topic!r}: header.frame_id {bad[0]!r} is not rosbag.frames.{role} "
            f"= {want!r}; set rosbag.frames.{role}={bad[0]} (and publish its tf)")


def _insertions(msgs: list, topic: str) -> list:
    """[(pose (3,), InsertionResult), ...] from the insert topic's JSON messages."""
    from bctoolkit.metrics.insertion import InsertionResult

    out = []
    for i, (_, m) in enumerate(msgs):
        try:
            d = json.loads(m.data)
            out.append((np.asarray(d["pose"], dtype=np.float64).reshape(3),
                        InsertionResult(**d["result"])))
        except (ValueError, KeyError, TypeError) as e:
            raise ObservationError(f"rosbag: topic {topic!r}: insertion {i} is not JSON "
                                   f"{{\"pose\": [x, y, theta], \"result\": {{...}}}} "
                                   f"({type(e).__name__}: {e})") from None
    return out


def _truth(msgs: list, world: str, topic: str) -> np.ndarray | None:
    """Planar (x, y, θ) of the last ground-truth PoseStamped, or None."""
    if not msgs:
        return None
    m = msgs[-1][1]
    _check_frame(topic, {m.header.frame_id}, world, "world")
    X = X_of_transform(m.pose.position, m.pose.orientation)
    return np.array([X[0, 3], X[1, 3], np.arctan2(X[1, 0], X[0, 0])])


def read_bag(cfg: RosbagConfig, near: float, far: float) -> BagRecording:
    """Decode the bag of ``cfg``: vision frames (images before the first probe), probes,
    insertions, truth and scenario; depths valid in [near, far] [m]. Typed errors for bad
    bags (see the module docstring)."""
    path = Path(cfg.path)
    reader = _open_reader(path)
    try:
        roles = _check_connections(reader, cfg.topics, path, REQUIRED[cfg.tool_pose])
        msgs = _load_messages(reader, roles)
    finally:
        reader.close()
    s = _BagStreams(msgs, cfg, near, far)
    depth_at = {ns_of_stamp(m.header.stamp): m for _, m in s.images}
    named = {mk["depth_stamp"] for mk in s.markers}
    first = s.markers[0]["start"] if s.markers else None
    vision = [m for ns, m in depth_at.items() if ns not in named and (first is None or ns < first)]
    rec = BagRecording()
    rec.depths = [s.depth(m) for m in vision]
    rec.probes = [s.probe(i, mk, depth_at) for i, mk in enumerate(s.markers)]
    rec.inserts = _insertions(msgs.get("insert"), cfg.topics.insert)
    rec.ground_truth = _truth(msgs.get("ground_truth"), cfg.frames.world, cfg.topics.ground_truth)
    rec.scenario_yaml = msgs.get("scenario")[-1][1].data if msgs.get("scenario") else ""
    return rec


# ----------------------------------------------------------------------------- the adapter
@register("adapter", "rosbag")
class RosbagAdapter(RobotAdapter):
    """Plays back a ROS 2 bag (MCAP/sqlite3): depth, F/T, tf, probe markers (open-loop)."""

    Config = RosbagConfig

    def __init__(self, cfg: RosbagConfig, scenario=None, task=None, rng=None):
        from bctoolkit.core.observations import DEPTH_FAR, DEPTH_NEAR

        self.cfg = cfg
        K = task.intrinsics if task is not None else None
        rec = read_bag(cfg, K.near if K else DEPTH_NEAR, K.far if K else DEPTH_FAR)
        self.depths, self.probes, self.inserts = rec.depths, rec.probes, rec.inserts
        self.scenario_yaml = rec.scenario_yaml
        self._gt = rec.ground_truth
        if self._gt is None and scenario is not None and scenario.hole_pose is not None:
            self._gt = np.asarray(scenario.hole_pose, dtype=np.float64)
        if cfg.check_scenario and scenario is not None and rec.scenario_yaml:
            check_same_task(rec.scenario_yaml, scenario, cfg.path, owner="rosbag")
        self._next_depth = 0
        self._used_probes: set[int] = set()
        self._used_inserts: set[int] = set()

    @property
    def recorded_actions(self) -> list:
        """The recorded probes' actions, in recorded order."""
        return [o.action for o in self.probes]

    def observe_depth(self):
        if self._next_depth >= len(self.depths):
            raise NotAvailableError(
                f"rosbag: all {len(self.depths)} vision frames of {self.cfg.path} (images "
                f"before the first probe) were used; ask for fewer (vision.frames)")
        self._next_depth += 1
        return self.depths[self._next_depth - 1]

    def probe(self, action):
        i = first_unused_match([o.action.as_array() for o in self.probes], action.as_array(),
                         self._used_probes, self.cfg.atol)
        if i is None:
            raise NotAvailableError(
                f"rosbag: no unused recorded probe matches {action}; recorded actions: "
                f"{[tuple(np.round(a.as_array(), 6)) for a in self.recorded_actions]}. A "
                f"recording is open-loop: use policy.kind=recorded (bctoolkit run does)")
        return self.probes[i]

    def insert(self, pose):
        x = np.asarray(pose, dtype=np.float64).reshape(3)
        i = first_unused_match([p for p, _ in self.inserts], x, self._used_inserts, self.cfg.atol)
        if i is None:
            raise NotAvailableError(
                f"rosbag: {self.cfg.path} holds no insertion at pose {x.tolist()} (a recording "
                f"cannot insert at a new estimate); set insert=false")
        return self.inserts[i][1]

    def ground_truth(self) -> np.ndarray:
        if self._gt is None:
            raise NotAvailableError(
                f"rosbag: {self.cfg.path} has no ground truth (topic "
                f"{self.cfg.topics.ground_truth!r}); set scenario.hole_pose to the measured "
                f"hole pose [x, y, theta] (m, m, rad; the episode scores against it)")
        return self._gt.copy()


def bag_actions(path, topics: BagTopics | None = None) -> list:
    """The probe actions (ProbeAction) of a bag's probe markers, in recorded order (reads the
    probe topic only)."""
    from bctoolkit.core.actions import ProbeAction

    topics = topics or BagTopics()
    p = Path(path)
    reader = _open_reader(p)
    try:
        roles = _check_connections(reader, BagTopics(depth=None, probe=topics.probe), p,
                                   ("probe",))
        msgs = _load_messages(reader, {"probe": roles["probe"]})
    finally:
        reader.close()
    return [ProbeAction.from_array(_marker(i, m.data, topics.probe)["action"])
            for i, (_, m) in enumerate(msgs.get("probe"))]
