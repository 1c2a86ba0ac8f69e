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
contact point is the normal-force-weighted centroid of the contact points at the stop (the
centre of pressure that F/T localisation recovers), point 0 of the prediction; points 1..U
outline the contact patch (contact points / contact-surface vertices extreme along U
directions), as in the quasistatic model. A hypothesis whose simulation raises or
exceeds ``timeout`` seconds of wall time gets ``valid=False``; it never aborts the batch.

All physical parameters (stiffness, friction, gains, step) are this model's own config, not the
world's. ``workers > 1`` spreads hypotheses over a process pool (each worker builds the model once).
"""

from __future__ import annotations

import time
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import PluginConfig
from bctoolkit.core.interfaces import ContactModel
from bctoolkit.core.observations import ContactPrediction
from bctoolkit.core.pose import as_poses, relative, to_se3
from bctoolkit.core.registry import register

__all__ = ["DrakeContactModel"]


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
            "hydroelastic", description="hydroelastic: compliant peg pieces vs rigid block pieces "
            "(pressure-distributed patches, a meaningful centre of pressure); point: one point per pair")
        hydroelastic_modulus: float = Field(5e7, gt=0, description="Pa, compliant peg")
        resolution_hint: float = Field(0.01, gt=0, description="m, peg tessellation")
        speed: float | None = Field(0.1, gt=0, description="m/s set-point speed (None: task.speed); the "
                                     "quasi-static stop barely depends on it, the run time does")
        settle: float = Field(0.05, ge=0, description="s after the set-point reaches the bottom")
        timeout: float = Field(2.0, gt=0, description="s of wall time per hypothesis before valid=False")
        traj_samples: int = Field(16, ge=2, description="K: simulated poses on the descent grid")
        patch_points: int = Field(16, ge=0, description="U: points outlining the contact patch after the "
                                  "centre of pressure (as the quasistatic model)")
        workers: int = Field(0, ge=0, description="processes (0/1: in-process)")

    def __init__(self, cfg: Config, task):
        self.cfg = cfg
        self.task = task
        self._sim = None
        self._pool = None

    # ------------------------------------------------------------------ build (once)
    def _build(self):
        from pydrake.geometry import (
            AddCompliantHydroelasticProperties,
            AddContactMaterial,
            AddRigidHydroelasticProperties,
            Convex,
            HalfSpace,
            ProximityProperties,
        )
        from pydrake.math import RigidTransform
        from pydrake.multibody.plant import (
            AddMultibodyPlantSceneGraph,
            ApplyMultibodyPlantConfig,
            CoulombFriction,
            MultibodyPlantConfig,
        )
        from pydrake.multibody.tree import (
            PdControllerGains,
            PrismaticJoint,
            RevoluteJoint,
            SpatialInertia,
            UnitInertia,
        )
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder

        from bctoolkit.geometry.convex import convex_partition

        cfg, g = self.cfg, self.task.geometry
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, cfg.time_step)
        hydro = cfg.contact == "hydroelastic"
        model = "hydroelastic_with_fallback" if hydro else "point"
        ApplyMultibodyPlantConfig(MultibodyPlantConfig(time_step=cfg.time_step, contact_model=model,
                                                       discrete_contact_approximation="lagged"), plant)
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])

        def props(compliant: bool | None = None):
            p = ProximityProperties()
            AddContactMaterial(cfg.dissipation, cfg.stiffness, CoulombFriction(cfg.friction, cfg.friction), p)
            if hydro and compliant is True:
                AddCompliantHydroelasticProperties(cfg.resolution_hint, cfg.hydroelastic_modulus, p)
            elif hydro and compliant is False:
                AddRigidHydroelasticProperties(cfg.resolution_hint, p)
            return p

        world = plant.world_body()
        for k, V in enumerate(g.convex_pieces()):
            plant.RegisterCollisionGeometry(world, RigidTransform(), Convex(np.asarray(V, float).T, f"hole{k}"),
                                            f"hole{k}", props(compliant=False))
        plant.RegisterCollisionGeometry(world, RigidTransform([0, 0, -float(g.block_height)]), HalfSpace(),
                                        "table", props())
        inst = plant.AddModelInstance("peg")
        tiny = SpatialInertia(1e-3, np.zeros(3), UnitInertia(1e-4, 1e-4, 1e-4))
        bx = plant.AddRigidBody("px", inst, tiny)
        by = plant.AddRigidBody("py", inst, tiny)
        bz = plant.AddRigidBody("pz", inst, tiny)
        m, L = cfg.peg_mass, float(g.peg_length)
        x0, y0, x1, y1 = g.peg_profile.bounds
        peg = plant.AddRigidBody("peg", inst, SpatialInertia(
            m, np.zeros(3), UnitInertia.SolidBox(x1 - x0, y1 - y0, L)))  # COM at the tip (no gravity)
        jx = plant.AddJoint(PrismaticJoint("x", world.body_frame(), bx.body_frame(), [1, 0, 0]))
        jy = plant.AddJoint(PrismaticJoint("y", bx.body_frame(), by.body_frame(), [0, 1, 0]))
        jz = plant.AddJoint(PrismaticJoint("z", by.body_frame(), bz.body_frame(), [0, 0, 1]))
        jt = plant.AddJoint(RevoluteJoint("yaw", bz.body_frame(), peg.body_frame(), [0, 0, 1]))
        for k, P2 in enumerate(convex_partition(g.peg_profile)):
            P2 = np.asarray(P2, float)
            V = np.concatenate([np.c_[P2, np.zeros(len(P2))], np.c_[P2, np.full(len(P2), L)]])
            plant.RegisterCollisionGeometry(peg, RigidTransform(), Convex(V.T, f"peg{k}"), f"peg{k}",
                                            props(compliant=True))
        zeta = cfg.damping_ratio
        for j, kp, mass in ((jx, cfg.kp_xy, m), (jy, cfg.kp_xy, m), (jz, cfg.kp_z, m)):
            a = plant.AddJointActuator(f"a_{j.name()}", j)
            a.set_controller_gains(PdControllerGains(p=kp, d=2 * zeta * np.sqrt(kp * mass)))
        Izz = m * ((x1 - x0) ** 2 + (y1 - y0) ** 2) / 12
        a = plant.AddJointActuator("a_yaw", jt)
        a.set_controller_gains(PdControllerGains(p=cfg.kp_yaw, d=2 * zeta * np.sqrt(cfg.kp_yaw * Izz)))
        plant.Finalize()
        diagram = builder.Build()
        sim = Simulator(diagram)
        sim.Initialize()
        ctx = sim.get_mutable_context()
        pctx = plant.GetMyMutableContextFromRoot(ctx)
        plant.get_actuation_input_port(inst).FixValue(pctx, np.zeros(4))
        self._sim = dict(sim=sim, plant=plant, ctx=ctx, pctx=pctx, inst=inst, joints=(jx, jy, jz, jt),
                         des=plant.get_desired_state_input_port(inst),
                         gcf=plant.get_generalized_contact_forces_output_port(inst),
                         cres=plant.get_contact_results_output_port(), peg=peg)

    # ------------------------------------------------------------------ one dip
    def _dip(self, X_OT0: np.ndarray) -> tuple:
        """Guarded dip from the planar start pose X_OT0 (3,) in O (tip at approach height).
        Returns (in_contact, tip z_O at stop, contact point p_O (3,) or None, traj q (T, 4))."""
        if self._sim is None:
            self._build()
        s, cfg, task = self._sim, self.cfg, self.task
        sim, plant, ctx, pctx = s["sim"], s["plant"], s["ctx"], s["pctx"]
        z0 = task.approach_height
        q0 = np.array([X_OT0[0], X_OT0[1], z0, X_OT0[2]])
        ctx.SetTime(0.0)
        plant.SetPositions(pctx, s["inst"], q0)
        plant.SetVelocities(pctx, s["inst"], np.zeros(4))
        sim.Initialize()
        v = cfg.speed or task.speed
        D = task.max_displacement
        t_end = D / v + cfg.settle
        h = cfg.time_step * cfg.check_every
        fix = s["des"].FixValue(pctx, np.r_[q0, np.zeros(4)])
        traj = [q0.copy()]
        t, wall0, contact = 0.0, time.perf_counter(), False
        while t < t_end:
            t += h
            zd = z0 - min(v * t, D)
            vd = -v if v * t < D else 0.0
            fix.GetMutableData().set_value(np.array([q0[0], q0[1], zd, q0[3], 0.0, 0.0, vd, 0.0]))
            sim.AdvanceTo(t)
            q = plant.GetPositions(pctx, s["inst"])
            if not np.all(np.isfinite(q)):
                raise FloatingPointError("non-finite peg state")
            traj.append(q.copy())
            F = s["gcf"].Eval(pctx)
            if np.linalg.norm(F[:3]) > task.force_threshold:
                contact = True
                break
            if time.perf_counter() - wall0 > cfg.timeout:
                raise TimeoutError("drake dip exceeded its wall-clock timeout")
        p_O, patch = None, None
        if contact:
            cr = s["cres"].Eval(pctx)
            p_O, patch = self._centre_of_pressure(cr), self._patch_points(cr)
        return contact, float(traj[-1][2]), p_O, np.asarray(traj), patch

    @staticmethod
    def _patch_points(cr) -> np.ndarray:
        """All contact points (point pairs) and contact-surface vertices (hydroelastic), (m, 3) in O."""
        pts = [np.asarray(cr.point_pair_contact_info(k).contact_point()) for k in range(cr.num_point_pair_contacts())]
        for k in range(cr.num_hydroelastic_contacts()):
            surf = cr.hydroelastic_contact_info(k).contact_surface()
            mesh = surf.poly_mesh_W() if surf.is_triangle() is False else surf.tri_mesh_W()
            pts += [np.asarray(mesh.vertex(i)) for i in range(mesh.num_vertices())]
        return np.asarray(pts).reshape(-1, 3)

    @staticmethod
    def _centre_of_pressure(cr) -> np.ndarray | None:
        """Where the resultant contact wrench's line of action meets the mean contact height
        (what F/T localisation recovers), in the simulation (O) frame."""
        f, M, pts, w = np.zeros(3), np.zeros(3), [], []
        for k in range(cr.num_point_pair_contacts()):
            info = cr.point_pair_contact_info(k)
            fk, pk = np.asarray(info.contact_force()), np.asarray(info.contact_point())
            f, M = f + fk, M + np.cross(pk, fk)
            pts.append(pk)
            w.append(np.linalg.norm(fk))
        for k in range(cr.num_hydroelastic_contacts()):
            info = cr.hydroelastic_contact_info(k)
            F = info.F_Ac_W()
            fk, ck = np.asarray(F.translational()), np.asarray(info.contact_surface().centroid())
            f, M = f + fk, M + np.cross(ck, fk) + np.asarray(F.rotational())
            pts.append(ck)
            w.append(np.linalg.norm(fk))
        if not pts or np.linalg.norm(f) < 1e-9:
            return None
        from bctoolkit.metrics.contact import centre_of_pressure

        w = np.asarray(w) + 1e-12
        p_mean = (np.asarray(pts) * w[:, None]).sum(0) / w.sum()
        return centre_of_pressure(f, M, float(p_mean[2]), p_mean)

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
