"""Reduced dynamic Drake contact model S(x, a): the peg alone on x, y, z, yaw joints under
implicit PD (impedance-like) control, the hole block welded, a guarded descent as in the world.

Built **once** per (task, config) and reused for every hypothesis: the simulation runs in the
hypothesis' hole frame O (block welded at the origin of the simulation, table a half-space at
z = -block_height), and the peg starts at the relative pose X_OT = X_WO⁻¹ X_WT of the probe
(gravity is switched off: the F/T bias removal of the evidence cancels the peg weight, and the
planar transform leaves a z-up world invariant). Collision geometry is exact for the extruded
profiles: the block as ``geometry.convex_pieces()``, the peg as prisms of a convex partition of
its profile (point contact treats each piece as convex).

Guarded descent: the z set-point moves down at ``speed`` until ``max_displacement``; the dip
stops when the contact force on the peg exceeds ``force_threshold`` (the task's nominal value)
or after the set-point has reached the bottom and ``settle`` seconds passed. The predicted
contact point is the centre of pressure of the resultant contact wrench at the stop (what F/T
localisation recovers, :mod:`bctoolkit.sim.contact.wrench`), point 0 of the prediction; points
1..U outline the contact patch (contact points / contact-surface vertices extreme along U
directions), as in the quasistatic model. A hypothesis whose simulation raises or
exceeds ``timeout`` seconds of wall time gets ``valid=False``; it never aborts the batch.

All physical parameters (stiffness, friction, gains, step) are this model's own config, not the
world's. ``workers > 1`` spreads hypotheses over a process pool (each worker builds the model
once).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import PluginConfig
from bctoolkit.core.interfaces import ContactModel
from bctoolkit.core.observations import ContactPrediction
from bctoolkit.core.pose import as_poses, relative, to_se3
from bctoolkit.core.registry import register
from bctoolkit.sim.contact.wrench import body_contacts

__all__ = ["DrakeContactModel"]


@dataclass
class _DipSimulation:
    """The built plant and simulator of the reduced model, and the ports a dip reads."""

    simulator: object
    plant: object
    root: object
    plant_ctx: object
    peg_instance: object
    joints: tuple
    desired_state: object
    generalized_contact_forces: object
    contact_results: object
    peg: object
    inspector: object


@register("contact_model", "drake")
class DrakeContactModel(ContactModel):
    """Reduced Drake dip: PD-controlled peg (x, y, z, yaw joints) against the welded block."""

    class Config(PluginConfig):
        kind: Literal["drake"] = "drake"
        time_step: float = Field(2e-3, gt=0, description="s, discrete plant step (SAP, lagged)")
        check_every: int = Field(2, ge=1, description="plant steps between guard checks")
        peg_mass: float = Field(0.2, gt=0, description="kg")
        kp_xy: float = Field(2000.0, gt=0, description="N/m lateral stiffness of the PD")
        kp_z: float = Field(2000.0, gt=0, description="N/m vertical stiffness of the PD")
        kp_yaw: float = Field(20.0, gt=0, description="N·m/rad")
        damping_ratio: float = Field(1.0, gt=0)
        stiffness: float = Field(2e5, gt=0, description="N/m point-contact stiffness")
        dissipation: float = Field(0.5, ge=0, description="s/m Hunt-Crossley dissipation")
        friction: float = Field(0.3, ge=0, description="Coulomb friction coefficient")
        contact: Literal["point", "hydroelastic"] = Field(
            "hydroelastic", description="hydroelastic: compliant peg pieces vs rigid block "
            "pieces (pressure-distributed patches, a meaningful centre of pressure); point: one "
            "point per pair")
        hydroelastic_modulus: float = Field(5e7, gt=0, description="Pa, compliant peg")
        resolution_hint: float = Field(0.01, gt=0, description="m, peg tessellation")
        speed: float | None = Field(0.1, gt=0, description="m/s set-point speed (None: "
                                     "task.speed); the quasi-static stop barely depends on it, "
                                     "the run time does")
        settle: float = Field(0.05, ge=0, description="s after the set-point reaches the bottom")
        timeout: float = Field(2.0, gt=0,
                               description="s of wall time per hypothesis before valid=False")
        traj_samples: int = Field(16, ge=2, description="K: simulated poses on the descent grid")
        patch_points: int = Field(16, ge=0, description="U: points outlining the contact patch "
                                  "after the centre of pressure (as the quasistatic model)")
        workers: int = Field(0, ge=0, description="processes (0/1: in-process)")

    def __init__(self, cfg: Config, task):
        self.cfg = cfg
        self.task = task
        self._sim = None
        self._pool = None

    # ------------------------------------------------------------------ build (once)
    def _build(self):
        """The plant (block welded at O, table half-space, PD-driven peg), its simulator and
        the ports a dip reads."""
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder

        builder = DiagramBuilder()
        plant, scene_graph = self._make_plant(builder)
        self._register_block(plant)
        peg_instance, peg, joints = self._add_peg(plant)
        plant.Finalize()
        simulator = Simulator(builder.Build())
        simulator.Initialize()
        root = simulator.get_mutable_context()
        plant_ctx = plant.GetMyMutableContextFromRoot(root)
        plant.get_actuation_input_port(peg_instance).FixValue(plant_ctx, np.zeros(4))
        self._sim = _DipSimulation(
            simulator, plant, root, plant_ctx, peg_instance, joints,
            desired_state=plant.get_desired_state_input_port(peg_instance),
            generalized_contact_forces=plant.get_generalized_contact_forces_output_port(
                peg_instance),
            contact_results=plant.get_contact_results_output_port(), peg=peg,
            inspector=scene_graph.model_inspector())

    def _make_plant(self, builder):
        """Discrete plant (SAP, lagged) with this model's contact model; gravity off."""
        from pydrake.multibody.plant import (
            AddMultibodyPlantSceneGraph,
            ApplyMultibodyPlantConfig,
            MultibodyPlantConfig,
        )

        cfg = self.cfg
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, cfg.time_step)
        model = "hydroelastic_with_fallback" if cfg.contact == "hydroelastic" else "point"
        ApplyMultibodyPlantConfig(MultibodyPlantConfig(
            time_step=cfg.time_step, contact_model=model,
            discrete_contact_approximation="lagged"), plant)
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        return plant, scene_graph

    def _proximity(self, compliant: bool | None = None):
        """Contact properties: point stiffness, dissipation, friction; in hydroelastic mode
        compliant (True) or rigid (False) hydroelastic, or none (None: point contact)."""
        from pydrake.geometry import (
            AddCompliantHydroelasticProperties,
            AddContactMaterial,
            AddRigidHydroelasticProperties,
            ProximityProperties,
        )
        from pydrake.multibody.plant import CoulombFriction

        cfg = self.cfg
        hydro = cfg.contact == "hydroelastic"
        props = ProximityProperties()
        AddContactMaterial(cfg.dissipation, cfg.stiffness,
                           CoulombFriction(cfg.friction, cfg.friction), props)
        if hydro and compliant is True:
            AddCompliantHydroelasticProperties(cfg.resolution_hint, cfg.hydroelastic_modulus,
                                               props)
        elif hydro and compliant is False:
            AddRigidHydroelasticProperties(cfg.resolution_hint, props)
        return props

    def _register_block(self, plant) -> None:
        """The block's convex pieces (rigid) welded at O, the table a half-space below it."""
        from pydrake.geometry import Convex, HalfSpace
        from pydrake.math import RigidTransform

        g = self.task.geometry
        world = plant.world_body()
        for k, V in enumerate(g.convex_pieces()):
            plant.RegisterCollisionGeometry(world, RigidTransform(),
                                            Convex(np.asarray(V, float).T, f"hole{k}"),
                                            f"hole{k}", self._proximity(compliant=False))
        plant.RegisterCollisionGeometry(world, RigidTransform([0, 0, -float(g.block_height)]),
                                        HalfSpace(), "table", self._proximity())

    def _add_peg(self, plant):
        """The peg on x, y, z prismatic and a yaw revolute joint (tiny massless links), its
        collision prisms (compliant), and PD actuators with damping ratio ``damping_ratio``.
        Returns (model instance, peg body, joints (x, y, z, yaw))."""
        from pydrake.geometry import Convex
        from pydrake.math import RigidTransform
        from pydrake.multibody.tree import (
            PrismaticJoint,
            RevoluteJoint,
            SpatialInertia,
            UnitInertia,
        )

        from bctoolkit.geometry.convex import convex_partition

        cfg, g = self.cfg, self.task.geometry
        instance = plant.AddModelInstance("peg")
        tiny = SpatialInertia(1e-3, np.zeros(3), UnitInertia(1e-4, 1e-4, 1e-4))
        link_x = plant.AddRigidBody("px", instance, tiny)
        link_y = plant.AddRigidBody("py", instance, tiny)
        link_z = plant.AddRigidBody("pz", instance, tiny)
        mass, length = cfg.peg_mass, float(g.peg_length)
        x0, y0, x1, y1 = g.peg_profile.bounds
        peg = plant.AddRigidBody("peg", instance, SpatialInertia(  # COM at the tip (no gravity)
            mass, np.zeros(3), UnitInertia.SolidBox(x1 - x0, y1 - y0, length)))
        world = plant.world_body()
        joints = (
            plant.AddJoint(PrismaticJoint("x", world.body_frame(), link_x.body_frame(), [1, 0, 0])),
            plant.AddJoint(PrismaticJoint("y", link_x.body_frame(), link_y.body_frame(),
                                          [0, 1, 0])),
            plant.AddJoint(PrismaticJoint("z", link_y.body_frame(), link_z.body_frame(),
                                          [0, 0, 1])),
            plant.AddJoint(RevoluteJoint("yaw", link_z.body_frame(), peg.body_frame(),
                                         [0, 0, 1])),
        )
        for k, profile_piece in enumerate(convex_partition(g.peg_profile)):
            P2 = np.asarray(profile_piece, float)
            V = np.concatenate([np.c_[P2, np.zeros(len(P2))], np.c_[P2, np.full(len(P2), length)]])
            plant.RegisterCollisionGeometry(peg, RigidTransform(), Convex(V.T, f"peg{k}"),
                                            f"peg{k}", self._proximity(compliant=True))
        I_zz = mass * ((x1 - x0) ** 2 + (y1 - y0) ** 2) / 12
        self._add_pd_actuators(plant, joints, mass, I_zz)
        return instance, peg, joints

    def _add_pd_actuators(self, plant, joints, mass: float, I_zz: float) -> None:
        """PD gains kp per joint and d = 2 ζ √(kp m) (m the peg mass, I_zz for yaw)."""
        from pydrake.multibody.tree import PdControllerGains

        cfg = self.cfg
        zeta = cfg.damping_ratio
        gains = ((cfg.kp_xy, mass), (cfg.kp_xy, mass), (cfg.kp_z, mass), (cfg.kp_yaw, I_zz))
        for j, (kp, m) in zip(joints, gains, strict=True):
            actuator = plant.AddJointActuator(f"a_{j.name()}", j)
            actuator.set_controller_gains(PdControllerGains(p=kp, d=2 * zeta * np.sqrt(kp * m)))

    # ------------------------------------------------------------------ one dip
    def _dip(self, X_OT0: np.ndarray) -> tuple:
        """Guarded dip from the planar start pose X_OT0 (3,) in O (tip at approach height).
        Returns (in_contact, tip z_O at stop, centre of pressure p_O (3,) or None, traj q
        (T, 4), patch points (m, 3) in O or None)."""
        if self._sim is None:
            self._build()
        s, cfg, task = self._sim, self.cfg, self.task
        plant, plant_ctx = s.plant, s.plant_ctx
        z0 = task.approach_height
        q0 = np.array([X_OT0[0], X_OT0[1], z0, X_OT0[2]])
        s.root.SetTime(0.0)
        plant.SetPositions(plant_ctx, s.peg_instance, q0)
        plant.SetVelocities(plant_ctx, s.peg_instance, np.zeros(4))
        s.simulator.Initialize()
        speed = cfg.speed or task.speed
        D = task.max_displacement
        t_end = D / speed + cfg.settle
        h = cfg.time_step * cfg.check_every
        desired = s.desired_state.FixValue(plant_ctx, np.r_[q0, np.zeros(4)])
        traj = [q0.copy()]
        t, wall0, contact = 0.0, time.perf_counter(), False
        while t < t_end:
            t += h
            z_d = z0 - min(speed * t, D)
            v_d = -speed if speed * t < D else 0.0
            desired.GetMutableData().set_value(
                np.array([q0[0], q0[1], z_d, q0[3], 0.0, 0.0, v_d, 0.0]))
            s.simulator.AdvanceTo(t)
            q = plant.GetPositions(plant_ctx, s.peg_instance)
            if not np.all(np.isfinite(q)):
                raise FloatingPointError("non-finite peg state")
            traj.append(q.copy())
            F = s.generalized_contact_forces.Eval(plant_ctx)
            if np.linalg.norm(F[:3]) > task.force_threshold:
                contact = True
                break
            if time.perf_counter() - wall0 > cfg.timeout:
                raise TimeoutError("drake dip exceeded its wall-clock timeout")
        p_O, patch = None, None
        if contact:
            contacts = body_contacts(plant, s.inspector, s.contact_results.Eval(plant_ctx),
                                     s.peg.index())
            p_O, patch = contacts.centre_of_pressure(), contacts.region()
        return contact, float(traj[-1][2]), p_O, np.asarray(traj), patch

    def _dip_all(self, X_OT: np.ndarray) -> list:
        out = []
        for x in X_OT:
            try:
                out.append(self._dip(x))
            except Exception as e:  # a failed hypothesis is invalid, never fatal
                out.append(e)
        return out

    # ------------------------------------------------------------------ batch
    def simulate(self, poses, action: ProbeAction) -> ContactPrediction:
        from bctoolkit.core.actions import resample_descent
        from bctoolkit.sim.contact.quasistatic import extreme_points

        poses = as_poses(poses)
        N = poses.shape[0]
        task, cfg = self.task, self.cfg
        p_WT = task.probe_tool_pose(action)
        X_OT = relative(poses, p_WT[None, :])
        if cfg.workers > 1 and N > 1:
            res = self._pool_map(X_OT)
        else:
            if self._sim is None:
                self._build()  # a build error is a configuration error: raised, not per-hypothesis
            res = self._dip_all(X_OT)
        hole_z = task.hole_z
        in_c = np.zeros(N, bool)
        stop_z = np.zeros(N)
        U = cfg.patch_points
        pts = np.zeros((N, 1 + U, 3))
        mask = np.zeros((N, 1 + U), bool)
        valid = np.ones(N, bool)
        K = cfg.traj_samples
        X_traj = np.tile(np.eye(4), (N, K, 1, 1))
        for i, r in enumerate(res):
            if isinstance(r, BaseException):
                valid[i] = False
                continue
            contact, z_O, p_O, q, patch = r
            X_WO = to_se3(poses[i], hole_z)
            stop_z[i] = hole_z + z_O
            if contact and p_O is not None:
                in_c[i] = True
                mask[i, 0] = True
                pts[i, 0] = X_WO[:3, :3] @ p_O + X_WO[:3, 3]
                if U and patch is not None and len(patch):
                    ext, ok = extreme_points(patch[None, :, :2], np.ones((1, len(patch)), bool), U)
                    z_p = np.full(U, float(np.mean(patch[:, 2])))
                    P_O = np.c_[ext[0], z_p]
                    pts[i, 1:] = P_O @ X_WO[:3, :3].T + X_WO[:3, 3]
                    mask[i, 1:] = ok[0]
            X_OTq = to_se3(q[:, [0, 1, 3]], 0.0)
            X_OTq[:, 2, 3] = q[:, 2]
            X_traj[i] = resample_descent(X_WO @ X_OTq, task.max_displacement, K)
        return ContactPrediction(in_c, stop_z, pts, mask, valid, X_traj)

    # ------------------------------------------------------------------ pool
    def _pool_map(self, X_OT: np.ndarray) -> list:
        from concurrent.futures import ProcessPoolExecutor

        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.cfg.workers, initializer=_worker_init,
                                             initargs=(self.cfg.model_dump(), self.task))
        chunks = np.array_split(X_OT, self.cfg.workers)
        out = []
        for part in self._pool.map(_worker_run, chunks):
            out.extend(part)
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


_WORKER: DrakeContactModel | None = None


def _worker_init(cfg: dict, task) -> None:
    global _WORKER
    cfg = dict(cfg, workers=0)
    _WORKER = DrakeContactModel(DrakeContactModel.Config(**cfg), task)


def _worker_run(X_OT: np.ndarray) -> list:
    return _WORKER._dip_all(X_OT)
