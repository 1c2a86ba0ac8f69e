"""Write observation streams as a ROS 2 bag (the topics and markers of
:mod:`bctoolkit.sim.rosbag`, standard message types), with the ``rosbags`` library.

The bag keeps its own clock: depth frames and probes are laid out one after another from
``start_ns`` (a depth frame every ``frame_gap`` s; a probe's samples at ``start + t``), each
F/T sample and image with the tool pose on ``/tf`` at its stamp; the hand-eye mount X_TC and
the sensor mount X_TS go on ``/tf_static``. A probe's end depth image is stamped 1 ms after
its stop (so the tool pose it was taken at does not overwrite the probe's last sample).
Sample stamps are whole nanoseconds, strictly increasing: samples less than 1 ns apart (a
simulated segment's boundary repeats a sample 1e-16 s later) are spaced 1 ns apart.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

import numpy as np

from bctoolkit.core.errors import ConfigError
from bctoolkit.sim.rosbag import MSGTYPES, BagFrames, BagTopics, stamp_parts, transform_of_X

__all__ = ["BagWriter", "write_recording_bag", "DEFAULT_START_NS"]

#: the bag clock's first stamp [ns] (a fixed date, so exports are reproducible)
DEFAULT_START_NS = 1_800_000_000 * 1_000_000_000
_MS = 1_000_000


class BagWriter:
    """Append-only ROS 2 bag writer of depth frames, probes, insertions and the truth."""

    def __init__(self, path, X_TC: np.ndarray, *, topics: BagTopics | None = None,
                 frames: BagFrames | None = None, storage: Literal["mcap", "sqlite3"] = "mcap",
                 depth_encoding: Literal["32FC1", "64FC1", "16UC1"] = "32FC1",
                 start_ns: int = DEFAULT_START_NS, frame_gap: float = 0.033):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self.path = Path(path)
        if self.path.exists():
            raise ConfigError(f"export-bag --out {self.path}: exists already (a bag is a new "
                              f"directory); remove it or choose another path")
        self.ts = get_typestore(Stores.ROS2_HUMBLE)
        self.T = self.ts.types
        self.topics, self.frames = topics or BagTopics(), frames or BagFrames()
        self.depth_encoding = depth_encoding
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self.w = Writer(self.path, version=9, storage_plugin=plugin)
        self.w.open()
        self.conns: dict = {}
        self.X_TC = np.asarray(X_TC, dtype=np.float64)
        self.cursor = int(start_ns)
        self.gap = round(frame_gap * 1e9)
        self._static_sensor = False
        self._write_static(self.frames.camera, self.X_TC, self.cursor)

    # ------------------------------------------------------------------ messages
    def write_message(self, role: str, msg, ns: int) -> None:
        """Write ``msg`` (a ``self.T`` message of the role's type) on the topic of ``role``
        at log time ``ns``."""
        topic = getattr(self.topics, role)
        if topic is None:
            return
        if role not in self.conns:
            self.conns[role] = self.w.add_connection(topic, MSGTYPES[role], typestore=self.ts)
        self.w.write(self.conns[role], int(ns), self.ts.serialize_cdr(msg, MSGTYPES[role]))

    def header(self, ns: int, frame: str):
        """std_msgs/Header stamped ``ns`` [ns] in ``frame``."""
        sec, nsec = stamp_parts(ns)
        return self.T["std_msgs/msg/Header"](
            stamp=self.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame)

    def transform_stamped(self, ns: int, parent: str, child: str, X: np.ndarray):
        """geometry_msgs/TransformStamped of X_parent,child (4, 4) at ``ns``."""
        p, q = transform_of_X(X)
        T = self.T
        tr = T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=p[0], y=p[1], z=p[2]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))
        return T["geometry_msgs/msg/TransformStamped"](header=self.header(ns, parent),
                                                       child_frame_id=child, transform=tr)

    def _write_static(self, child: str, X: np.ndarray, ns: int) -> None:
        msg = self.T["tf2_msgs/msg/TFMessage"](
            transforms=[self.transform_stamped(ns, self.frames.tool, child, X)])
        self.write_message("tf_static", msg, ns)

    def _write_tool(self, ns: int, X_WT: np.ndarray) -> None:
        msg = self.T["tf2_msgs/msg/TFMessage"](
            transforms=[self.transform_stamped(ns, self.frames.world, self.frames.tool, X_WT)])
        self.write_message("tf", msg, ns)

    def _image(self, ns: int, depth: np.ndarray, valid: np.ndarray):
        enc = self.depth_encoding
        if enc == "16UC1":
            px = np.where(valid, np.round(depth * 1e3), 0).astype("<u2")
        else:
            px = np.where(valid, depth, 0.0).astype("<f4" if enc == "32FC1" else "<f8")
        h, w = px.shape
        return self.T["sensor_msgs/msg/Image"](
            header=self.header(ns, self.frames.camera), height=h, width=w, encoding=enc,
            is_bigendian=0, step=w * px.itemsize,
            data=np.frombuffer(px.tobytes(), dtype=np.uint8))

    def _camera_info(self, ns: int, K):
        T = self.T
        k = np.array([K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1], dtype=np.float64)
        p = np.array([K.fx, 0, K.cx, 0, 0, K.fy, K.cy, 0, 0, 0, 1, 0], dtype=np.float64)
        roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0,
                                                    do_rectify=False)
        return T["sensor_msgs/msg/CameraInfo"](
            header=self.header(ns, self.frames.camera), height=K.height, width=K.width,
            distortion_model="plumb_bob", d=np.zeros(5), k=k, r=np.eye(3).ravel(), p=p,
            binning_x=0, binning_y=0, roi=roi)

    def _string(self, text: str):
        return self.T["std_msgs/msg/String"](data=text)

    # ------------------------------------------------------------------ streams
    def _depth_at(self, ns: int, obs) -> None:
        """Tool pose on /tf (X_WC ∘ X_TC⁻¹), the image and its CameraInfo, at ``ns``."""
        self._write_tool(ns, obs.X_WC @ np.linalg.inv(self.X_TC))
        self.write_message("depth", self._image(ns, obs.depth, obs.valid), ns)
        self.write_message("camera_info", self._camera_info(ns, obs.intrinsics), ns)

    def add_depth(self, obs) -> None:
        """A vision-phase depth frame (DepthObservation) at the next frame slot."""
        self._depth_at(self.cursor, obs)
        self.cursor += self.gap

    def add_probe(self, obs) -> None:
        """A guarded probe (ContactObservation): its samples on /tf and the wrench topic,
        then its marker (and its end depth image, 1 ms after the stop)."""
        if not self._static_sensor:
            self._write_static(self.frames.sensor, obs.X_TS, self.cursor)
            self._static_sensor = True
        start = self.cursor
        stamps = _unique_stamps(start + np.round(np.asarray(obs.t) * 1e9).astype(np.int64))
        V3 = self.T["geometry_msgs/msg/Vector3"]
        for ns, X_WT, f in zip(stamps, obs.X_WT, obs.wrench_S):
            self._write_tool(int(ns), X_WT)
            wrench = self.T["geometry_msgs/msg/Wrench"](force=V3(x=f[0], y=f[1], z=f[2]),
                                                        torque=V3(x=f[3], y=f[4], z=f[5]))
            self.write_message("wrench", self.T["geometry_msgs/msg/WrenchStamped"](
                header=self.header(int(ns), self.frames.sensor), wrench=wrench), int(ns))
        stop = int(stamps[-1])
        marker = {"action": obs.action.as_array().tolist(), "start": start, "stop": stop,
                  "stop_reason": obs.stop_reason.value}
        if obs.depth is not None:
            marker["depth_stamp"] = stop + _MS
            self._depth_at(stop + _MS, obs.depth)
        self.write_message("probe", self._string(json.dumps(marker)), stop)
        self.cursor = stop + 10 * _MS

    def add_insert(self, pose, result) -> None:
        """A recorded insertion at planar ``pose`` with its InsertionResult."""
        d = {"pose": np.asarray(pose, float).tolist(), "result": result.to_dict()}
        self.write_message("insert", self._string(json.dumps(d)), self.cursor)
        self.cursor += self.gap

    def add_truth(self, x_true, hole_z: float) -> None:
        """The TRUE hole pose (x, y, θ) as the hole frame O in W at height ``hole_z``."""
        from bctoolkit.core.pose import to_se3

        p, q = transform_of_X(to_se3(np.asarray(x_true, float), hole_z))
        T = self.T
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
            orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))
        msg = T["geometry_msgs/msg/PoseStamped"](header=self.header(self.cursor,
                                                                      self.frames.world),
                                                 pose=pose)
        self.write_message("ground_truth", msg, self.cursor)

    def add_scenario(self, yaml_text: str) -> None:
        if yaml_text:
            self.write_message("scenario", self._string(yaml_text), self.cursor)

    def close(self) -> None:
        if self.w is not None:
            self.w.close()
            self.w = None


def _unique_stamps(ns: np.ndarray) -> np.ndarray:
    """Stamps [ns] made strictly increasing (a sample within 1 ns of the previous one, as at
    a simulated segment's boundary, moves 1 ns later), so each has its own tf sample."""
    out = ns.copy()
    for i in range(1, out.size):
        out[i] = max(out[i], out[i - 1] + 1)
    return out


def write_recording_bag(recording: dict, path, X_TC: np.ndarray, hole_z: float,
                        **kwargs) -> Path:
    """Write a recording (``bctoolkit.sim.replay.read_recording``'s dict) as a bag at
    ``path``: its scenario, truth, depth frames, probes and insertions in order (error events
    are dropped). ``kwargs`` go to :class:`BagWriter`."""
    bw = BagWriter(path, X_TC, **kwargs)
    try:
        bw.add_scenario(recording["attrs"].get("scenario_yaml", ""))
        if recording.get("ground_truth") is not None:
            bw.add_truth(recording["ground_truth"], hole_z)
        for kind, payload in recording["events"]:
            if kind == "depth":
                bw.add_depth(payload)
            elif kind == "probe":
                bw.add_probe(payload)
            elif kind == "insert":
                bw.add_insert(*payload)
    finally:
        bw.close()
    return Path(path)
