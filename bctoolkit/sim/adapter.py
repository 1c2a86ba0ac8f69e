"""``drake_iiwa``: the simulated robot behind the :class:`RobotAdapter` interface.

The world holds its OWN truth: the hole pose (``scenario.hole_pose`` or a uniform draw in
``scenario.bounds``), the true hand-eye transform (nominal ⊕ calibration error), friction,
contact stiffness, controller compliance, the sensor models of ``bctoolkit.sim.noise`` and, in
the ``realistic`` profile, the as-built instances of ``bctoolkit.sim.as_built`` (geometry,
table, camera intrinsics and artefacts, F/T mount, joint zero offsets, link lengths, peg) drawn
per scenario.
Observations report poses the way a real robot would: forward kinematics of the (noisy)
encoder readings and the NOMINAL hand-eye ``task.X_TC``, intrinsics and F/T mount ``X_TS``.
Every placement (vision pose, probe start, retract, insertion start) is commanded through the
nominal kinematics: IK for q_cmd, the arm at q_cmd − δq (``_place``); with
``as_built.approach`` the last part of the way to a probe start is run by the impedance
controller instead (``_approach_and_tare``), so the descent starts with its tracking error.

Guarded probe ``probe(a)`` (docs/architecture.md): the tool is moved (kinematically, at rest)
to X_WR ∘ a with its tip ``task.approach_height`` above the nominal block top, the F/T sensor is
tared after ``settle_time`` at rest, and the impedance setpoint descends along -z with the
task's speed profile (``task.descent_schedule``: ``contact_speed`` within ``contact_band`` of the
nominal landing heights, ``speed`` over ``descent_brake_distance`` before and
``descent_brake_after`` after each such band, ``descent_free_speed`` in the rest of free space),
then holds ``descent_hold``. The dip stops at the first F/T sample
with |f| > ``task.force_threshold`` (``FORCE_THRESHOLD``) or when the observed tip has
descended ``task.max_displacement`` (``MAX_DISPLACEMENT``; also when the setpoint has run
``max_displacement + overshoot`` and the arm has settled). The returned series runs from the
start of the descent (t = 0) to the stop sample inclusive, one sample per plant step
(``physics.time_step``, 2 ms);
the stop height is the last row of ``X_WT``. Then the arm retracts (kinematically) to the
start pose.

A probe lands slowly (the schedule's contact speed near the top face), stops within a few
tens of µm of the first-contact height (encoder noise, one sample of F/T latency, contact
compliance) and lands with a small tilt, which on a flat landing decides which part of the
patch carries the load (docs/contact-fidelity.md); its wrench locates the centre of pressure
where the world's contact forces act (``last_probe_truth``). A probe over the pocket descends
``max_displacement`` unless it meets the pocket floor; off the block it ends by max
displacement (the table is out of reach of the default dip). Measured figures: see
docs/decisions.md, 'World: what a guarded probe gives'.
"""

from __future__ import annotations

import json
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from bctoolkit.core.config import PluginConfig
from bctoolkit.core.errors import SimulationError, WorkspaceError
from bctoolkit.core.interfaces import RobotAdapter
from bctoolkit.core.registry import register
from bctoolkit.sim.as_built import (
    AsBuiltConfig,
    Profile,
    X_WO_as_built,
    approach_start,
    draw_as_built,
    scenario_stream,
    table_offset,
    true_intrinsics,
    true_sensor_wrench_map,
    world_geometry,
)
from bctoolkit.sim.iiwa.config import ControllerConfig, HardwareConfig, InsertConfig, PhysicsConfig
from bctoolkit.sim.noise import (
    DepthNoiseConfig,
    EncoderNoiseConfig,
    FTNoiseConfig,
    HandEyeErrorConfig,
)

__all__ = ["DrakeIiwaAdapter"]


def _resolved(section, profile: str):
    """A sensor model's config with ``enabled`` resolved: null means on unless ``ideal``."""
    on = section.enabled if section.enabled is not None else profile != "ideal"
    return section.model_copy(update={"enabled": bool(on)})


class DrakeIiwaConfig(PluginConfig):
    """World realism and robot parameters. ``profile`` (``bctoolkit.sim.as_built``): ``ideal``
    (the world equals the model: no noise, no calibration error), ``nominal`` (sensor noise,
    hand-eye error, friction, compliance) or ``realistic`` (also the as-built deviations of
    ``as_built``, drawn per scenario). Every model has its own ``enabled`` switch (null: follow
    the profile). ``ideal: true`` is the older spelling of ``profile: ideal``."""

    kind: Literal["drake_iiwa"] = "drake_iiwa"
    profile: Profile = Field("nominal", description="ideal | nominal | realistic")
    ideal: bool = Field(False, description="same as profile: ideal")
    as_built: AsBuiltConfig = Field(default_factory=AsBuiltConfig)
    physics: PhysicsConfig = Field(default_factory=PhysicsConfig)
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    insert: InsertConfig = Field(default_factory=InsertConfig)
    hardware: HardwareConfig = Field(default_factory=HardwareConfig)
    depth_noise: DepthNoiseConfig = Field(default_factory=DepthNoiseConfig)
    ft_noise: FTNoiseConfig = Field(default_factory=FTNoiseConfig)
    encoder_noise: EncoderNoiseConfig = Field(default_factory=EncoderNoiseConfig)
    hand_eye: HandEyeErrorConfig = Field(default_factory=HandEyeErrorConfig)
    settle_time: float = Field(0.02, ge=0, description="s at rest before the tare")
    overshoot: float = Field(0.002, ge=0, description="m the setpoint runs past max_displacement")
    descent_free_speed: float | None = Field(
        0.05, gt=0, le=0.5, description="m/s of the dip's setpoint outside the contact bands of "
        "the task's descent schedule and the brakes around them (the slow contact_speed bands "
        "are kept); null: the scenario's probe.speed throughout")
    descent_brake_distance: float = Field(
        0.008, ge=0, description="m before each contact band run at the scenario's probe.speed "
        "(not descent_free_speed), so the arm enters the band settled")
    descent_brake_after: float = Field(
        0.003, ge=0, description="m after each contact band run at the scenario's probe.speed "
        "before descent_free_speed resumes")
    descent_hold: float = Field(0.3, ge=0, description="s the setpoint holds at the end of the dip "
                                "for the arm to settle (a stop ends it earlier)")
    depth_at_probe_end: bool = Field(False, description="take a depth image at each probe's stop")
    wall_clock_limit: float = Field(30.0, gt=0, description="s of wall time per simulated segment")
    record: str | None = Field(None, description="HDF5 file recording every observation/action")

    @model_validator(mode="after")
    def _one_profile(self):
        if self.ideal and self.profile != "nominal" and self.profile != "ideal":
            raise ValueError(f"ideal: true contradicts profile: {self.profile}; set only "
                             f"profile (ideal | nominal | realistic)")
        return self

    def world_profile(self) -> str:
        """The effective profile (``ideal: true`` means ``ideal``)."""
        return "ideal" if self.ideal else self.profile


@register("adapter", "drake_iiwa")
class DrakeIiwaAdapter(RobotAdapter):
    """Drake iiwa14 + ATI F/T + wrist depth camera world (guarded probes, insertion)."""

    Config = DrakeIiwaConfig

    def __init__(self, cfg: DrakeIiwaConfig, scenario, task, rng: np.random.Generator):
        from bctoolkit.sim.iiwa.world import IiwaWorld, X_TS_of

        self.cfg = cfg
        self.scenario = scenario
        self.task = task
        self.profile = cfg.world_profile()
        rng_pose, rng_he, rng_depth, rng_ft, rng_enc = rng.spawn(5)
        if scenario.hole_pose is not None:
            self._x_true = np.asarray(scenario.hole_pose, dtype=np.float64)
        else:
            self._x_true = task.bounds.sample(1, rng_pose)[0]
        # the per-scenario world stream (never seen by an estimator): the as-built draw, and in
        # the realistic profile the calibration draws too
        stream = scenario_stream(task.geometry.cfg, self._x_true, rng.spawn(1)[0])
        r_draw, r_he, r_enc, r_cam = stream.spawn(4)
        if self.profile == "realistic":
            rng_he = r_he
        self._rng_depth, self._rng_enc, self._rng_cam = rng_depth, rng_enc, r_cam
        self._init_sensors(rng_he, rng_ft, r_enc if self.profile == "realistic" else rng_enc)
        self.as_built = draw_as_built(cfg.as_built, self.profile, task.geometry, task.intrinsics,
                                      r_draw)
        self._init_as_built()
        self.world = IiwaWorld(self.geometry_world, self.X_WO, self.X_TC_true, self.K_true,
                               cfg.physics, cfg.controller, cfg.hardware, cfg.wall_clock_limit,
                               X_W_table=table_offset(self._x_true, self.as_built),
                               joint_origin_error=self.as_built.delta_p_joints,
                               peg_length_model=task.geometry.peg_length,
                               peg_edge_break=self.as_built.peg.get("edge_break", 0.0))
        self._check_workspace()
        #: the NOMINAL F/T mount (what observations carry; the world reads in X_TS ∘ X_SSt)
        self.X_TS = X_TS_of(task.geometry.peg_length)
        self.dt = cfg.physics.time_step
        #: TRUE state at the last probe's stop (experiment runner / benches only): X_WT, and
        #: the contacts on the peg (contact_points_W (K, 3), contact_forces_W (K, 3), W) and
        #: their exact centre of pressure from the resultant wrench (contact_cop_W (1, 3), or
        #: (0, 3) without contact) and region (contact_region_W (K, 3): contact-surface
        #: vertices, or the contact points of point contact)
        self.last_probe_truth: dict | None = None
        #: the controller's state at the start of the last guarded move after a simulated
        #: approach (``as_built.approach``): setpoint − pose (3,) m and the tool velocity (3,) m/s,
        #: both in the controller's (nominal) view, W; None without it
        self.last_approach: dict | None = None
        self.recorder = None
        if cfg.record:
            from bctoolkit.sim.replay import Recorder

            self.recorder = Recorder(cfg.record, scenario, self._x_true)
            self.recorder.f.attrs["world_draw_json"] = json.dumps(self.world_draw)

    def _init_sensors(self, rng_he, rng_ft, rng_offset) -> None:
        """Hand-eye error, F/T model and encoder offsets, each on per the profile."""
        from bctoolkit.sim.noise import FTSensorModel, sample_hand_eye_error

        cfg, profile = self.cfg, self.profile
        self.delta_TC = sample_hand_eye_error(_resolved(cfg.hand_eye, profile), rng_he)
        self.X_TC_true = self.task.X_TC @ self.delta_TC
        self._depth_cfg = _resolved(cfg.depth_noise, profile)
        self.ft = FTSensorModel(_resolved(cfg.ft_noise, profile), rng_ft)
        enc = cfg.encoder_noise
        self._enc_on = bool(_resolved(enc, profile).enabled)
        self._enc_offset = (rng_offset.standard_normal(7) * enc.offset_sigma if self._enc_on
                            else np.zeros(7))

    def _init_as_built(self) -> None:
        """The world's own instances from the draw: geometry, hole pose, camera intrinsics,
        F/T mount, joint zero offsets."""
        from bctoolkit.sim.noise import rotation_from_rotvec

        d, task = self.as_built, self.task
        self.geometry_world = world_geometry(task.geometry, d)
        self.X_WO = X_WO_as_built(self._x_true, self.geometry_world, d)
        self.K_true = true_intrinsics(task.intrinsics, d)
        self.X_SSt = self._A_SSt = None
        if d.mount:
            self.X_SSt = np.eye(4)
            self.X_SSt[:3, :3] = rotation_from_rotvec(d.mount["rotvec"])
            self.X_SSt[:3, 3] = d.mount["translation"]
            self._A_SSt = true_sensor_wrench_map(self.X_SSt)
        self.delta_q = d.delta_q
        self._kin_on = bool(d.kinematics)

    @property
    def world_draw(self) -> dict:
        """This scenario's world draw (profile, as-built deviations, hand-eye error δ and the
        encoder offsets; m, rad), for recordings and episode summaries."""
        from scipy.spatial.transform import Rotation

        out = self.as_built.summary()
        rotvec = Rotation.from_matrix(self.delta_TC[:3, :3]).as_rotvec()
        out["hand_eye"] = {"rotvec": rotvec.tolist(),
                           "translation": self.delta_TC[:3, 3].tolist()}
        out["encoder_offset"] = self._enc_offset.tolist()
        return out

    # ------------------------------------------------------------------ helpers
    def _check_workspace(self) -> None:
        """WorkspaceError (world closed) unless IK reaches the insertion's start and bottom
        poses at the TRUE hole pose and at the four xy corners of the prior bounds."""
        from bctoolkit.core.pose import to_se3

        ic, task = self.cfg.insert, self.task
        z_top = task.hole_z + ic.approach_height
        z_bottom = task.hole_z - ic.depth_fraction * task.geometry.pocket_depth - ic.overshoot
        lo, hi, yaw = task.bounds.lo, task.bounds.hi, float(task.bounds.center[2])
        checks = [("scenario.hole_pose", self._x_true)]
        checks += [("scenario.bounds", np.array([x, y, yaw])) for x in (lo[0], hi[0])
                   for y in (lo[1], hi[1])]
        for field, pose in checks:
            for z in (z_top, z_bottom):
                try:
                    self.world.solve_ik(to_se3(pose, z))
                except WorkspaceError as e:
                    self.world.close()
                    what = ("the TRUE hole pose" if field == "scenario.hole_pose"
                            else "a corner of the prior bounds (the estimate may lie there)")
                    raise WorkspaceError(
                        f"{field}: the arm cannot insert at {what}, planar pose "
                        f"{np.round(pose, 4).tolist()}: {e}; move scenario.bounds.center (and "
                        f"hole_pose) within reach or shrink scenario.bounds.half_xy") from None

    def _encoders(self, q: np.ndarray) -> np.ndarray:
        """Joint readings of the true joint angles q: the zero offsets δq of the kinematic
        error (the controller's model then puts the tool where fk(reading) says), encoder
        offset and white noise."""
        base = q + self.delta_q if self._kin_on else q.copy()
        if not self._enc_on:
            return base
        white = self._rng_enc.standard_normal(q.shape) * self.cfg.encoder_noise.sigma
        return base + self._enc_offset + white

    def _place(self, X_WT: np.ndarray, q_seed: np.ndarray | None = None) -> np.ndarray:
        """Put the arm at rest where the controller's NOMINAL kinematics puts X_WT: the
        commanded joints q_cmd, i.e. the true joints q_cmd − δq. Returns the true q."""
        w = self.world
        seed = w.q() if q_seed is None else q_seed
        q = w.solve_ik(X_WT, seed + self.delta_q) - self.delta_q
        w.set_positions(q)
        return q

    def _teleport(self, X_WT: np.ndarray, what: str):
        try:
            return self._place(X_WT)
        except WorkspaceError as e:
            if self.recorder is not None:
                self.recorder.add_error(what, str(e))
            raise

    def _sensed(self, w_S: np.ndarray) -> np.ndarray:
        """The true wrench (in the nominal S) as the sensor reads it: in its TRUE frame."""
        if self._A_SSt is None:
            return w_S
        return self._A_SSt @ w_S

    def _recover(self, what: str, err: Exception, X0: np.ndarray) -> None:
        """After a failed segment: record the error, put the arm back at rest at X0."""
        if self.recorder is not None:
            self.recorder.add_error(what, str(err))
        w = self.world
        q = w.q()
        q_seed = q if np.isfinite(q).all() else np.asarray(self.cfg.controller.q_nominal, float)
        w.set_positions(q_seed)
        self._place(X0, q_seed)

    def _settle_and_tare(self):
        self.ft.reset_filter()
        if self.cfg.settle_time > 0:
            def cb(t, w, q, p, log):
                self.ft.measure(self._sensed(w), self.dt)
            self.world.run_segment(self.world.X_WT_ctrl()[:3, 3], 1.0, self.cfg.settle_time, cb)
        else:
            self.ft.measure(self._sensed(self.world.true_wrench()), self.dt)
        self.ft.tare(10)

    def _approach_from(self, X0: np.ndarray) -> np.ndarray | None:
        """Where the simulated approach to X0 starts (commanded pose), None when it is off: the
        last ``as_built.approach.distance`` of the way from the arm's present (commanded)
        position."""
        if not self.as_built.approach:
            return None
        w = self.world
        p_from = w.fk(w.q() + self.delta_q)[:3, 3]
        X = np.array(X0, dtype=np.float64)
        X[:3, 3] = approach_start(p_from, X0[:3, 3], self.cfg.as_built.approach.distance)
        return X

    def _approach_and_tare(self, X_from: np.ndarray, X0: np.ndarray) -> np.ndarray:
        """The approach from X_from to X0 under the impedance controller (``speed``, then
        ``final_speed`` over the last ``final_distance``), ``settle_time`` after the setpoint
        arrives, then the tare. Returns the setpoint (controller's view) there."""
        w, a = self.world, self.cfg.as_built.approach
        self.ft.reset_filter()
        X_d = w.X_WT_ctrl()
        d = X0[:3, 3] - X_from[:3, 3]
        n = float(np.linalg.norm(d))
        u = d / n if n > 0 else np.zeros(3)
        p_end = X_d[:3, 3] + d
        brake = min(a.final_distance, n)
        pieces = [(p_end - brake * u, a.speed, (n - brake) / a.speed),
                  (p_end, a.final_speed, brake / a.final_speed + self.cfg.settle_time)]

        def cb(t, wr, q, p, log):
            self.ft.measure(self._sensed(wr), self.dt)
        for p_goal, v, duration in pieces:
            if duration > 0:
                w.run_segment(p_goal, v, duration, cb, X_WT_d0=X_d)
            X_d = X_d.copy()
            X_d[:3, 3] = p_goal
        if n == 0 and self.cfg.settle_time == 0:  # nothing simulated: one sample to tare on
            self.ft.measure(self._sensed(w.true_wrench()), self.dt)
        self.ft.tare(10)
        q, v = w.q(), w.plant.GetVelocities(w.plant_ctx, w.arm)
        self.last_approach = {"error": (X_d[:3, 3] - w.fk(q)[:3, 3]).tolist(),
                              "velocity": (w.tool_jacobian(q)[3:] @ v).tolist()}
        return X_d

    def _depth_now(self, t: float):
        """A depth image: rendered through the TRUE intrinsics at the TRUE camera pose, the
        camera's as-built artefacts, the range noise; reported with the NOMINAL intrinsics at
        the camera pose the encoders and the nominal hand-eye give."""
        from bctoolkit.core.observations import DepthObservation
        from bctoolkit.sim.noise import apply_depth_noise

        clean = self.world.render_depth()
        correlated = None
        cam = self.as_built.camera
        if cam:
            from bctoolkit.sim.as_built import correlated_field, distort_depth, flying_pixels

            cc = self.cfg.as_built.camera
            clean = distort_depth(clean, self.K_true, cam["k1"])
            clean = flying_pixels(clean, cc.p_flying, cc.edge_threshold, self._rng_cam)
            clean = clean * (1.0 + cam["bias_rel"])
            correlated = cc.correlated_rel * correlated_field(clean.shape, cc.correlation_px,
                                                              self._rng_cam)
        noisy = apply_depth_noise(clean, self.K_true, self._depth_cfg, self._rng_depth,
                                  correlated)
        X_WC = self.world.fk(self._encoders(self.world.q())) @ self.task.X_TC
        return DepthObservation.from_raw(noisy, self.task.intrinsics, X_WC, t)

    # ------------------------------------------------------------------ RobotAdapter
    def observe_depth(self):
        """A depth image from the vision pose (tool above the reference, ``observe_height``)."""
        self._teleport(self.task.observe_X_WT(), "observe_depth")
        obs = self._depth_now(self.world.root.get_time())
        if self.recorder is not None:
            self.recorder.add_depth(obs)
        return obs

    def probe(self, action):
        """Guarded probe of ``action`` -> :class:`ContactObservation` (see module doc)."""
        from bctoolkit.core.observations import ContactObservation, StopReason

        task, w = self.task, self.world
        X0 = task.probe_start_X_WT(action)
        X_from = self._approach_from(X0)
        self._teleport(X0 if X_from is None else X_from, f"probe({action})")
        try:
            X_set = None if X_from is None else self._approach_and_tare(X_from, X0)
            if X_set is None:
                self._settle_and_tare()
            z0_obs = w.fk(self._encoders(w.q()))[2, 3]
            t0 = w.root.get_time()
            rows_t, rows_w, rows_X = [], [], []
            thr, dmax = task.force_threshold, task.max_displacement

            def cb(t, wr, q, p, log):
                if rows_t and t - t0 <= rows_t[-1] + 0.5 * self.dt:  # a segment repeats the last
                    return None
                X = w.fk(self._encoders(q))
                f = self.ft.measure(self._sensed(wr), self.dt)
                rows_t.append(t - t0)
                rows_w.append(f)
                rows_X.append(X)
                if f[:3] @ f[:3] > thr * thr:
                    return StopReason.FORCE_THRESHOLD.value
                if z0_obs - X[2, 3] >= dmax:
                    return StopReason.MAX_DISPLACEMENT.value
                return None

            travel = dmax + self.cfg.overshoot
            # the setpoint runs the task's speed profile (slow near the nominal landing heights);
            # each piece continues the previous one's setpoint and holds the settled orientation
            X_d = w.X_WT_ctrl().copy() if X_set is None else X_set.copy()
            p0 = X_d[:3, 3].copy()
            pieces = task.descent_schedule(travel, self.cfg.descent_free_speed,
                                           self.cfg.descent_brake_distance,
                                           self.cfg.descent_brake_after)
            for i, (d0, d1, v) in enumerate(pieces):
                X_d[:3, 3] = p0 - [0.0, 0.0, d0]
                hold = self.cfg.descent_hold if i == len(pieces) - 1 else 0.0
                log = w.run_segment(p0 - [0.0, 0.0, d1], v, (d1 - d0) / v + hold, cb, X_WT_d0=X_d)
                if log.stop:
                    break
        except SimulationError as e:
            self._recover(f"probe({action})", e, X0)
            raise
        reason = log.stop or StopReason.MAX_DISPLACEMENT.value
        self.last_probe_truth = {"X_WT": w.X_WT_true(), **w.contact_truth()}
        X_WT = np.asarray(rows_X)
        depth = self._depth_now(w.root.get_time()) if self.cfg.depth_at_probe_end else None
        obs = ContactObservation(np.asarray(rows_t), np.asarray(rows_w), X_WT, StopReason(reason),
                                 action, X_WT @ task.X_TC, self.X_TS, depth)
        self._place(X0)  # retract to the start pose
        if self.recorder is not None:
            self.recorder.add_probe(obs, truth=self.last_probe_truth)
        return obs

    def insert(self, pose):
        """Insert the peg at the estimated planar hole pose under impedance control."""
        from bctoolkit.core.pose import as_poses, to_se3
        from bctoolkit.metrics.insertion import InsertionResult, insertion_outcome

        x = as_poses(pose, "insert(pose)")[0]
        ic, w, g = self.cfg.insert, self.world, self.geometry_world  # the as-built parts
        hz_true = float(self.X_WO[2, 3])
        X0 = to_se3(x, self.task.hole_z + ic.approach_height)
        self._teleport(X0, f"insert({x.tolist()})")
        try:
            self._settle_and_tare()
        except SimulationError as e:
            self._recover(f"insert({x.tolist()})", e, X0)
            raise
        w_rest = w.true_wrench()
        target = ic.depth_fraction * g.pocket_depth
        R_WS = (w.X_WT_true() @ self.X_TS)[:3, :3]
        stats = {"lat": 0.0, "f": 0.0, "depth": -np.inf}
        t0 = w.root.get_time()

        def cb(t, wr, q, p, log):
            fc = wr[:3] - w_rest[:3]
            f_W = R_WS @ fc
            stats["lat"] = max(stats["lat"], float(np.hypot(f_W[0], f_W[1])))
            stats["f"] = max(stats["f"], float(np.linalg.norm(fc)))
            stats["depth"] = hz_true - p[2]
            f_meas = self.ft.measure(self._sensed(wr), self.dt)
            if np.linalg.norm(f_meas[:3]) > ic.force_limit:
                return "force_limit"
            if stats["depth"] >= target:
                return "depth"
            return None

        try:
            log = self._insert_descent(X0, target, cb)
        except SimulationError as e:
            self._recover(f"insert({x.tolist()})", e, X0)
            raise
        reason = log.stop or "time_limit"
        if reason == "depth":  # at depth: inside the pocket, or beside the block?
            X_OT = np.linalg.inv(self.X_WO) @ w.X_WT_true()
            reason = insertion_outcome(g, X_OT, ic.depth_fraction, ic.pocket_tolerance)
        res = InsertionResult(success=reason == "success", final_depth=float(stats["depth"]),
                              max_lateral_force=stats["lat"], max_force=stats["f"],
                              duration=float(w.root.get_time() - t0), reason=reason)
        self._place(X0)
        if self.recorder is not None:
            self.recorder.add_insert(x, res)
        return res

    def _insert_descent(self, X0: np.ndarray, target: float, cb):
        """The insertion's setpoint from X0 down ``approach_height + target + overshoot``: at
        ``free_speed`` to ``free_band`` above the nominal block top, then at ``speed``, within
        ``time_limit`` of simulated time in all. Returns the last segment's log."""
        ic, w = self.cfg.insert, self.world
        travel = ic.approach_height + target + ic.overshoot
        p_end = X0[:3, 3] - [0.0, 0.0, travel]
        d_free = ic.approach_height - ic.free_band
        if ic.free_speed is None or ic.free_speed == ic.speed or d_free <= 0:
            return w.run_segment(p_end, ic.speed, ic.time_limit, cb)
        X_d = w.X_WT_ctrl()  # where the single-speed setpoint starts too
        p_mid = X_d[:3, 3] + (p_end - X_d[:3, 3]) * (d_free / travel)
        t_free = min(float(np.linalg.norm(p_mid - X_d[:3, 3])) / ic.free_speed, ic.time_limit)
        log = w.run_segment(p_mid, ic.free_speed, t_free, cb, X_WT_d0=X_d)
        if log.stop or t_free >= ic.time_limit:
            return log
        X_d[:3, 3] = p_mid
        return w.run_segment(p_end, ic.speed, ic.time_limit - t_free, cb, X_WT_d0=X_d)

    def ground_truth(self) -> np.ndarray:
        """The TRUE planar hole pose (3,) (experiment runner only)."""
        return self._x_true.copy()

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()
            self.recorder = None
        self.world.close()
