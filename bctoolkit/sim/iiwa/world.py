"""The Drake world: KUKA iiwa14 + ATI-like F/T sensor + peg + wrist depth camera, a table and
the hole block at its TRUE pose, simulated with a discrete MultibodyPlant (SAP, lagged).

Frames (docs/architecture.md): W world (table top z = 0, robot base at the origin); F the
flange (z out of the flange); S the F/T sensor frame on the tool side of the sensor, z along
the tool direction (ATI convention: z points away from the robot); T the tool (peg tip
centre, z up the peg), X_TS = [Ry(π), (0, 0, peg_length)]; C the camera (z forward); O the
hole block (top face on the pocket axis).

F/T: the reaction of the weld joint between sensor (parent, frame S) and peg (child, frame
S on the peg) is Drake's F_CJc_Jc: the spatial force of the sensor on the peg at S,
expressed in S, i.e. exactly the toolkit's wrench convention (reordered from [τ; f] to
[f; τ]). At rest it reads -m_peg g along S's z (the sensor holds the peg up, S z points down).

Segments of motion that carry no information (moving between probes, retracting) are done
kinematically: the arm state is reset to the IK solution at rest. The guarded dip and the
insertion (and, when the adapter asks, the approach to a probe start) are simulated dynamically
under the impedance controller.

The world's arm may differ from the model (``joint_origin_error``: link lengths; the peg's
true length): the plant's defaults are the NOMINAL model, which IK, :meth:`IiwaWorld.fk` and the
controller use; the simulation context alone carries the as-built joint origins and peg mount
(frame parameters), so the true tool pose is :meth:`IiwaWorld.X_WT_true`.
"""

from __future__ import annotations

import shutil
import tempfile
import time
import weakref
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bctoolkit.core.errors import SimulationError, WorkspaceError
from bctoolkit.sim.iiwa.config import ControllerConfig, HardwareConfig, PhysicsConfig
from bctoolkit.sim.iiwa.controller import make_impedance_controller, rotation_error
from bctoolkit.sim.robot_model import MODEL_SDF

__all__ = ["IiwaWorld", "SegmentLog", "MODEL_SDF", "flange_height_at_zero", "X_FT_of", "X_TS_of",
           "peg_piece_vertices"]

#: centre (x, y) of the table top in W, m (its top is z = 0)
TABLE_CENTER_XY = (0.5, 0.0)
#: height of the flange above the base at q = 0 (sum of the public offsets), m
FLANGE_HEIGHT_Q0 = 0.1575 + 0.2025 + 0.2045 + 0.2155 + 0.1845 + 0.2155 + 0.081 + 0.045


def flange_height_at_zero() -> float:
    return FLANGE_HEIGHT_Q0


def _R_FT() -> np.ndarray:
    """Ry(π): the tool's z is opposite to the flange's, x opposite too (tool yaw 0 at the
    nominal posture)."""
    return np.diag([-1.0, 1.0, -1.0])


def X_FT_of(sensor_height: float, peg_length: float) -> np.ndarray:
    """Tool (peg tip) pose in the flange frame: sensor then peg along F's z."""
    X = np.eye(4)
    X[:3, :3] = _R_FT()
    X[2, 3] = sensor_height + peg_length
    return X


def X_TS_of(peg_length: float) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = _R_FT()
    X[2, 3] = peg_length
    return X


@dataclass
class SegmentLog:
    """Samples of one simulated segment (one per plant step)."""

    t: list = field(default_factory=list)
    wrench_meas: list = field(default_factory=list)  # tared F/T measurement [f; τ] in S
    wrench_true: list = field(default_factory=list)  # noise-free weld reaction [f; τ] in S
    q_obs: list = field(default_factory=list)  # encoder readings
    p_WT_true: list = field(default_factory=list)  # true tool origin
    stop: str | None = None
    failure: str | None = None


class IiwaWorld:
    """Builds the diagram once; then :meth:`teleport`, :meth:`run_segment`, :meth:`render_depth`.

    ``geometry``: a geometry plugin instance; ``X_WO``: TRUE hole pose (4, 4); ``X_TC_true``:
    the TRUE camera pose in T (nominal ⊕ calibration error); ``intrinsics``: the TRUE camera
    intrinsics; ``X_W_table``: the TRUE table's offset from its nominal pose (4, 4; None: none);
    ``joint_origin_error``: (8, 3) m, the TRUE displacement of joints 1-7's origins on their
    parent links and of the flange on link 7 (None: none); ``peg_length_model``: the NOMINAL peg
    length the model (IK, fk, controller) uses (None: the geometry's, which is the TRUE one);
    ``peg_edge_break``: m, a 45° chamfer on the peg tip's bottom edge (collision only).
    """

    def __init__(self, geometry, X_WO: np.ndarray, X_TC_true: np.ndarray, intrinsics,
                 physics: PhysicsConfig | None = None, controller: ControllerConfig | None = None,
                 hardware: HardwareConfig | None = None, wall_clock_limit: float = 30.0,
                 renderer: bool = True, X_W_table: np.ndarray | None = None,
                 joint_origin_error: np.ndarray | None = None,
                 peg_length_model: float | None = None, peg_edge_break: float = 0.0):
        t0 = time.perf_counter()
        self.geometry = geometry
        self.physics = physics or PhysicsConfig()
        self.ctrl_cfg = controller or ControllerConfig()
        self.hw = hardware or HardwareConfig()
        self.X_WO = np.asarray(X_WO, dtype=np.float64)
        self.X_TC_true = np.asarray(X_TC_true, dtype=np.float64)
        self.intrinsics = intrinsics
        self.X_W_table = None if X_W_table is None else np.asarray(X_W_table, dtype=np.float64)
        self.wall_clock_limit = float(wall_clock_limit)
        self.has_renderer = bool(renderer)
        self.peg_length = float(geometry.peg_length)  # TRUE
        self.peg_length_model = (self.peg_length if peg_length_model is None
                                 else float(peg_length_model))
        self.joint_origin_error = (None if joint_origin_error is None else
                                   np.asarray(joint_origin_error, float).reshape(8, 3))
        self.peg_edge_break = float(peg_edge_break)
        self.X_FT = X_FT_of(self.hw.sensor_height, self.peg_length_model)
        self.X_TS = X_TS_of(self.peg_length_model)
        #: the world's arm differs from the model: the controller's pose is fk(q), not the true one
        self.model_differs = (self.joint_origin_error is not None
                              or self.peg_length_model != self.peg_length)
        self._check_block_on_table()
        self._tmp = Path(tempfile.mkdtemp(prefix="bctoolkit_world_"))
        self._cleanup = weakref.finalize(self, shutil.rmtree, str(self._tmp), True)
        self._resync = False  # a failed AdvanceTo leaves the simulator stale: re-initialise
        try:
            self._build()
        except Exception:
            shutil.rmtree(self._tmp, ignore_errors=True)
            raise
        self.build_time = time.perf_counter() - t0

    # ------------------------------------------------------------------ construction
    def _check_block_on_table(self) -> None:
        """WorkspaceError unless the hole block's footprint at the TRUE pose X_WO lies on the
        table top (a square of ``hardware.table_size`` around ``TABLE_CENTER_XY``)."""
        corners_O = np.asarray(self.geometry.block_footprint.exterior.coords, float)[:, :2]
        X = self.X_WO
        xy = corners_O @ X[:2, :2].T + X[:2, 3] if np.isfinite(X).all() else np.full((1, 2), np.inf)
        half = 0.5 * self.hw.table_size
        if np.all(np.abs(xy - TABLE_CENTER_XY) <= half + 1e-9):
            return
        lo = [TABLE_CENTER_XY[0] - half, TABLE_CENTER_XY[1] - half]
        hi = [TABLE_CENTER_XY[0] + half, TABLE_CENTER_XY[1] + half]
        raise WorkspaceError(
            f"the hole block at p_WO = {np.round(X[:2, 3], 4).tolist()} m is not on the table "
            f"(x in [{lo[0]:.3g}, {hi[0]:.3g}] m, y in [{lo[1]:.3g}, {hi[1]:.3g}] m, W); move "
            f"scenario.hole_pose and scenario.bounds.center onto the table within reach of the "
            f"iiwa14 (the default prior is centred at [0.55, 0, 0])")

    def _contact_props(self, compliant: bool = False):
        from pydrake.geometry import (
            AddCompliantHydroelasticProperties,
            AddContactMaterial,
            ProximityProperties,
        )
        from pydrake.multibody.plant import CoulombFriction

        ph = self.physics
        props = ProximityProperties()
        # point stiffnesses of two geometries combine in series: give each 2 k
        AddContactMaterial(ph.dissipation, 2.0 * ph.contact_stiffness,
                           CoulombFriction(ph.friction, ph.friction), props)
        if ph.contact == "hydroelastic":
            if compliant:
                AddCompliantHydroelasticProperties(0.002, ph.hydroelastic_modulus, props)
            else:
                from pydrake.geometry import AddRigidHydroelasticProperties

                AddRigidHydroelasticProperties(0.002, props)
        return props

    def _build(self):
        """The diagram: plant (arm, F/T sensor, peg, table, block at the TRUE pose), the
        impedance controller, the simulator and its contexts, the depth camera."""
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder

        builder = DiagramBuilder()
        plant, scene_graph = self._make_plant(builder)
        arm = self._add_arm(plant)
        sensor = self._add_ft_sensor(plant, arm)
        peg, weld = self._add_peg(plant, arm, sensor)
        self._add_table_and_block(plant)
        plant.Finalize()
        self._set_actuator_inertia(plant, arm)
        self._exclude_arm_self_collisions(plant, scene_graph, arm)
        self.T = peg.body_frame()
        cc = self.ctrl_cfg
        controller = builder.AddSystem(make_impedance_controller(
            plant, self.T, cc.K_trans, cc.K_rot, cc.zeta, cc.k_null, cc.q_nominal))
        builder.Connect(plant.get_state_output_port(arm), controller.state_port)
        builder.Connect(controller.get_output_port(0), plant.get_actuation_input_port(arm))
        self.diagram = builder.Build()
        self.plant, self.scene_graph, self.arm = plant, scene_graph, arm
        self.controller = controller
        # no joint is ever removed from this plant, so a joint's index is its ordinal (the
        # reaction forces port's order)
        self.weld_index = int(weld.index())
        self._reaction_port = plant.get_reaction_forces_output_port()
        self.simulator = Simulator(self.diagram)
        self.root = self.simulator.get_mutable_context()
        self.plant_ctx = plant.GetMyMutableContextFromRoot(self.root)
        self.sg_ctx = scene_graph.GetMyContextFromRoot(self.root)
        self.fk_ctx = plant.CreateDefaultContext()  # for kinematics of observed joint angles
        self.q_lo = plant.GetPositionLowerLimits()
        self.q_hi = plant.GetPositionUpperLimits()
        self.depth_camera = self._depth_camera()
        self._set_true_frames(arm)
        self.set_positions(np.asarray(self.ctrl_cfg.q_nominal, float))
        self.simulator.Initialize()

    def _set_true_frames(self, arm) -> None:
        """The as-built joint origins and peg mount, in the simulation context only (the plant's
        defaults, hence IK, fk and the controller, stay nominal)."""
        from pydrake.math import RigidTransform

        pl, ctx = self.plant, self.plant_ctx
        if self.joint_origin_error is not None:
            frames = [pl.GetJointByName(f"iiwa_joint_{i}", arm).frame_on_parent()
                      for i in range(1, 8)] + [pl.GetFrameByName("iiwa_flange", arm)]
            for frame, dp in zip(frames, self.joint_origin_error):
                X = frame.GetPoseInParentFrame(ctx)
                frame.SetPoseInParentFrame(ctx, RigidTransform(X.rotation(),
                                                               X.translation() + dp))
        if self.peg_length_model != self.peg_length:
            self.frame_S_peg.SetPoseInParentFrame(ctx, RigidTransform(X_TS_of(self.peg_length)))

    def _make_plant(self, builder):
        """Discrete plant (SAP, lagged) and scene graph, with the VTK (EGL) renderer."""
        from pydrake.geometry import MakeRenderEngineVtk, RenderEngineVtkParams
        from pydrake.multibody.plant import (
            AddMultibodyPlantSceneGraph,
            DiscreteContactApproximation,
        )

        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=self.physics.time_step)
        plant.set_discrete_contact_approximation(DiscreteContactApproximation.kLagged)
        if self.has_renderer:
            scene_graph.AddRenderer("vtk",
                                    MakeRenderEngineVtk(RenderEngineVtkParams(backend="EGL")))
        return plant, scene_graph

    def _add_arm(self, plant):
        """The iiwa14 model welded to the world at its base, with the world's joint damping."""
        from pydrake.multibody.parsing import Parser

        arm = Parser(plant).AddModels(str(MODEL_SDF))[0]
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", arm))
        for i in range(1, 8):
            plant.GetJointByName(f"iiwa_joint_{i}", arm).set_default_damping(
                self.physics.joint_damping)
        return arm

    def _add_ft_sensor(self, plant, arm):
        """The F/T sensor body (a cylinder) welded at the flange F: body frame at its mount
        face, S at its tool-side face (``sensor_height`` along F's z)."""
        from pydrake.math import RigidTransform
        from pydrake.multibody.tree import SpatialInertia, UnitInertia

        hw = self.hw
        mass, radius, height = hw.sensor_mass, hw.sensor_radius, hw.sensor_height
        G_sensor = UnitInertia.SolidCylinder(radius, height, [0, 0, 1]).ShiftFromCenterOfMass(
            [0, 0, -height / 2])
        sensor = plant.AddRigidBody("ft_sensor", arm,
                                    SpatialInertia(mass, [0, 0, height / 2], G_sensor))
        plant.WeldFrames(plant.GetFrameByName("iiwa_flange", arm), sensor.body_frame(),
                         RigidTransform())
        plant.RegisterVisualGeometry(sensor, RigidTransform([0, 0, height / 2]),
                                     _cylinder(radius, height), "ft_sensor_visual",
                                     [0.6, 0.6, 0.65, 1.0])
        return sensor

    def _add_peg(self, plant, arm, sensor):
        """The peg (body frame = T: tip centre, z up the peg; solid steel box inertia of its
        profile's bounds) welded to the sensor at S (the weld whose reaction is the F/T
        reading), its collision pieces (compliant prisms of a convex partition) and visual.
        Returns (peg body, weld joint)."""
        from pydrake.common import MemoryFile
        from pydrake.geometry import Convex, InMemoryMesh, Mesh
        from pydrake.math import RigidTransform
        from pydrake.multibody.tree import SpatialInertia, UnitInertia, WeldJoint

        from bctoolkit.geometry.convex import convex_partition

        g, hw, L = self.geometry, self.hw, self.peg_length
        self.m_peg = hw.peg_density * float(g.peg_profile.area) * L
        bx0, by0, bx1, by1 = g.peg_profile.bounds
        centroid = g.peg_profile.centroid
        p_com = np.array([centroid.x, centroid.y, L / 2])
        G = UnitInertia.SolidBox(bx1 - bx0, by1 - by0, L).ShiftFromCenterOfMass(-p_com)
        peg = plant.AddRigidBody("peg", arm, SpatialInertia(self.m_peg, p_com, G))
        frame_S_sensor = plant.AddFrame(_fixed_frame("ft_S", sensor.body_frame(),
                                                     RigidTransform([0, 0, hw.sensor_height])))
        # nominal mount (the model's); the TRUE peg length goes into the simulation context
        frame_S_peg = plant.AddFrame(_fixed_frame("ft_S_on_peg", peg.body_frame(),
                                                  RigidTransform(self.X_TS)))
        self.frame_S_peg = frame_S_peg
        weld = plant.AddJoint(WeldJoint("ft_weld", frame_S_sensor, frame_S_peg,
                                        RigidTransform()))
        peg_props = self._contact_props(compliant=True)
        for k, poly in enumerate(convex_partition(g.peg_profile)):
            verts = peg_piece_vertices(poly, g.peg_profile, L, self.peg_edge_break)
            shape = Convex(InMemoryMesh(mesh_file=MemoryFile(_hull_obj(verts), ".obj",
                                                             f"peg{k}.obj")))
            plant.RegisterCollisionGeometry(peg, RigidTransform(), shape, f"peg_piece_{k}",
                                            peg_props)
        peg_obj = self._tmp / "peg.obj"
        g.peg_obj(str(peg_obj))
        if hw.render_peg:
            plant.RegisterVisualGeometry(peg, RigidTransform(), Mesh(str(peg_obj)), "peg_visual",
                                         [0.75, 0.75, 0.78, 1.0])
        return peg, weld

    def _add_table_and_block(self, plant) -> None:
        """The table (a box, top at z = 0, moved by ``X_W_table``) and the hole block anchored to
        the world at the TRUE pose X_WO: its mesh (hydroelastic) or its convex pieces (point
        contact)."""
        from pydrake.common import MemoryFile
        from pydrake.geometry import Box, Convex, InMemoryMesh, Mesh
        from pydrake.math import RigidTransform

        g = self.geometry
        world = plant.world_body()
        size = self.hw.table_size
        X_W_table = RigidTransform([*TABLE_CENTER_XY, -0.025])
        if self.X_W_table is not None:
            X_W_table = RigidTransform(self.X_W_table) @ X_W_table
        plant.RegisterCollisionGeometry(world, X_W_table, Box(size, size, 0.05), "table",
                                        self._contact_props())
        plant.RegisterVisualGeometry(world, X_W_table, Box(size, size, 0.05), "table_visual",
                                     [0.45, 0.4, 0.35, 1.0])
        X_WO = RigidTransform(self.X_WO)
        block_props = self._contact_props()
        hole_obj = self._tmp / "hole.obj"  # the collision mesh (hydroelastic) and the visual
        g.hole_obj(str(hole_obj))
        if self.physics.contact == "hydroelastic":
            plant.RegisterCollisionGeometry(world, X_WO, Mesh(str(hole_obj)), "hole_block",
                                            block_props)
        else:
            for k in range(len(g.convex_pieces())):
                mesh = MemoryFile(g.convex_piece_obj(k), ".obj", f"hole{k}.obj")
                plant.RegisterCollisionGeometry(world, X_WO, Convex(InMemoryMesh(mesh_file=mesh)),
                                                f"hole_piece_{k}", block_props)
        plant.RegisterVisualGeometry(world, X_WO, Mesh(str(hole_obj)), "hole_visual",
                                     [0.55, 0.6, 0.7, 1.0])

    def _set_actuator_inertia(self, plant, arm) -> None:
        """Rotor inertia and gear ratio on the actuators (without the reflected rotor inertia
        the wrist oscillates; see docs/decisions.md, 'World: reflected rotor inertia')."""
        for i, idx in enumerate(plant.GetJointActuatorIndices(arm)):
            actuator = plant.get_joint_actuator(idx)
            actuator.set_default_rotor_inertia(self.physics.rotor_inertia[i])
            actuator.set_default_gear_ratio(self.physics.gear_ratio)

    @staticmethod
    def _exclude_arm_self_collisions(plant, scene_graph, arm) -> None:
        """The arm, sensor and peg never collide with one another."""
        from pydrake.geometry import CollisionFilterDeclaration

        bodies = [plant.get_body(b) for b in plant.GetBodyIndices(arm)]
        arm_set = plant.CollectRegisteredGeometries(bodies)
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(arm_set))

    def _depth_camera(self):
        """The wrist depth camera of ``intrinsics`` (its pose is given per render)."""
        from pydrake.geometry import ClippingRange, DepthRange, DepthRenderCamera, RenderCameraCore
        from pydrake.math import RigidTransform
        from pydrake.systems.sensors import CameraInfo

        K, hw = self.intrinsics, self.hw
        # CameraIntrinsics puts pixel centres at integers (OpenCV); RenderEngineVtk samples
        # CameraInfo's pixel (u, v) at u + 0.5 (see bctoolkit/sim/render/vtk.py)
        info = CameraInfo(K.width, K.height, K.fx, K.fy, K.cx + 0.5, K.cy + 0.5)
        core = RenderCameraCore("vtk", info, ClippingRange(hw.camera_near, hw.camera_far),
                                RigidTransform())
        return DepthRenderCamera(core, DepthRange(hw.camera_near * 1.01, hw.camera_far * 0.99))

    def close(self):
        self._cleanup()

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: np.ndarray) -> np.ndarray:
        """X_WT (4, 4) of joint angles q through the model's kinematics."""
        self.plant.SetPositions(self.fk_ctx, self.arm, q)
        X_WT = self.plant.CalcRelativeTransform(self.fk_ctx, self.plant.world_frame(), self.T)
        return X_WT.GetAsMatrix4()

    def fk_flange(self, q: np.ndarray) -> np.ndarray:
        self.plant.SetPositions(self.fk_ctx, self.arm, q)
        F = self.plant.GetFrameByName("iiwa_flange", self.arm)
        X_WF = self.plant.CalcRelativeTransform(self.fk_ctx, self.plant.world_frame(), F)
        return X_WF.GetAsMatrix4()

    def tool_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(6, 7) spatial-velocity Jacobian [ω; v] of T's origin in W (the model's), at q."""
        from pydrake.multibody.tree import JacobianWrtVariable

        self.plant.SetPositions(self.fk_ctx, self.arm, q)
        return self.plant.CalcJacobianSpatialVelocity(
            self.fk_ctx, JacobianWrtVariable.kV, self.T, np.zeros(3), self.plant.world_frame(),
            self.plant.world_frame())

    def q(self) -> np.ndarray:
        return self.plant.GetPositions(self.plant_ctx, self.arm).copy()

    def X_WT_true(self) -> np.ndarray:
        X_WT = self.plant.CalcRelativeTransform(self.plant_ctx, self.plant.world_frame(), self.T)
        return X_WT.GetAsMatrix4()

    def X_WT_ctrl(self) -> np.ndarray:
        """The tool pose as the controller sees it (the nominal model of the true joints q); the
        true pose when the world's arm equals the model."""
        return self.fk(self.q()) if self.model_differs else self.X_WT_true()

    def solve_ik(self, X_WT_goal: np.ndarray, q_seed: np.ndarray | None = None,
                 tol_p: float = 1e-6, tol_R: float = 1e-5) -> np.ndarray:
        """Damped-least-squares IK of the tool pose within joint limits; several seeds.

        Raises :class:`WorkspaceError` when no seed converges."""
        from pydrake.multibody.tree import JacobianWrtVariable

        pl, ctx = self.plant, self.fk_ctx
        X_goal = np.asarray(X_WT_goal, dtype=np.float64)
        q_nom = np.asarray(self.ctrl_cfg.q_nominal, float)
        yaw_goal = np.arctan2(X_goal[1, 0], X_goal[0, 0])
        X_nom = self.fk(q_nom)
        yaw_nom = np.arctan2(X_nom[1, 0], X_nom[0, 0])
        dyaw = (yaw_goal - yaw_nom + np.pi) % (2 * np.pi) - np.pi
        lim7 = self.q_hi[6] - 0.02
        seeds = [] if q_seed is None else [np.asarray(q_seed, float)]
        for q7 in (q_nom[6] - dyaw, q_nom[6] - dyaw + 2 * np.pi, q_nom[6] - dyaw - 2 * np.pi):
            s = q_nom.copy()
            if abs(q7) > lim7:  # put the rest of the yaw on joint 1
                s[0] += np.sign(q7) * (abs(q7) - lim7) * -1.0
                q7 = np.sign(q7) * lim7
            s[6] = q7
            seeds.append(s)
        lo, hi = self.q_lo + 1e-4, self.q_hi - 1e-4
        best = np.inf
        for q in seeds:
            q = np.clip(q.copy(), lo, hi)
            for _ in range(60):
                pl.SetPositions(ctx, self.arm, q)
                X = pl.CalcRelativeTransform(ctx, pl.world_frame(), self.T).GetAsMatrix4()
                e = np.concatenate([rotation_error(X_goal[:3, :3], X[:3, :3]),
                                    X_goal[:3, 3] - X[:3, 3]])
                err_p, err_R = np.linalg.norm(e[3:]), np.linalg.norm(e[:3])
                best = min(best, err_p + 0.1 * err_R)
                if err_p < tol_p and err_R < tol_R:
                    return q
                J = pl.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kQDot, self.T,
                                                   np.zeros(3), pl.world_frame(), pl.world_frame())
                lam2 = 1e-6 if err_p + err_R > 1e-3 else 1e-9
                JJt = J @ J.T + lam2 * np.eye(6)
                dq = J.T @ np.linalg.solve(JJt, e)
                N = np.eye(7) - J.T @ np.linalg.solve(JJt, J)
                dq += N @ (0.05 * (q_nom - q))
                q = np.clip(q + dq, lo, hi)
        raise WorkspaceError(
            f"IK failed for the tool pose p_WT = {np.round(X_goal[:3, 3], 4).tolist()} m, yaw "
            f"{np.degrees(yaw_goal):.1f} deg (residual {best:.2e}); keep probe/insertion targets "
            f"within reach of the iiwa14 (0.35-0.75 m from the base, above the table)")

    # ------------------------------------------------------------------ state
    def set_positions(self, q: np.ndarray) -> None:
        """Kinematic reset: arm at q at rest; the controller holds the current tool pose and
        its nullspace term the posture q."""
        self.plant.SetPositions(self.plant_ctx, self.arm, q)
        self.plant.SetVelocities(self.plant_ctx, self.arm, np.zeros(self.plant.num_velocities()))
        X = self.X_WT_ctrl()
        self.controller.set_plan(X, X[:3, 3], 1.0, self.root.get_time())
        self.controller.q_nom = np.asarray(q, dtype=float).copy()  # nullspace holds this posture

    def teleport(self, X_WT: np.ndarray) -> np.ndarray:
        """Move (kinematically) to the tool pose X_WT; returns q."""
        q = self.solve_ik(X_WT, self.q())
        self.set_positions(q)
        return q

    def true_wrench(self) -> np.ndarray:
        """Noise-free F/T wrench [f; τ] (6,) of the sensor on the peg, in S, about S."""
        F = self._reaction_port.Eval(self.plant_ctx)[self.weld_index]
        return np.concatenate([F.translational(), F.rotational()])

    def contact_truth(self, min_force: float = 1e-6) -> dict:
        """TRUE contacts on the peg now, in W [m, N, N·m] (ground truth for benches):

        - ``contact_points_W`` (K, 3), ``contact_forces_W`` (K, 3): one row per contact, the
          force of the block/table on the peg at the hydroelastic surface's (area) centroid or
          the point contact;
        - ``contact_cop_W`` (1, 3) or (0, 3): the exact centre of pressure, where the resultant
          wrench's line of action (each hydroelastic patch's own moment included) meets the
          mean contact height;
        - ``contact_region_W`` (R, 3): the vertices of every contact surface carrying more than
          ``min_force`` [N], or the points of point contacts (no surface)."""
        from bctoolkit.sim.contact.wrench import body_contacts

        contact_results = self.plant.get_contact_results_output_port().Eval(self.plant_ctx)
        contacts = body_contacts(self.plant, self.scene_graph.model_inspector(), contact_results,
                                 self.T.body().index())
        cop = contacts.centre_of_pressure()
        return {"contact_points_W": contacts.p_WC, "contact_forces_W": contacts.f_C_W,
                "contact_cop_W": np.zeros((0, 3)) if cop is None else cop[None],
                "contact_region_W": contacts.region(min_force)}

    def X_WC_true(self) -> np.ndarray:
        return self.X_WT_true() @ self.X_TC_true

    def render_depth(self) -> np.ndarray:
        """Clean depth image (H, W) [m] from the TRUE camera pose; inf/0 = no return."""
        if not self.has_renderer:
            from bctoolkit.core.errors import NotAvailableError

            raise NotAvailableError("IiwaWorld.render_depth: built with renderer=False; build "
                                    "the world with renderer=True for depth images")
        qo = self.scene_graph.get_query_output_port().Eval(self.sg_ctx)
        from pydrake.math import RigidTransform

        img = qo.RenderDepthImage(self.depth_camera, self.scene_graph.world_frame_id(),
                                  RigidTransform(self.X_WC_true()))
        return np.array(img.data, dtype=np.float64)[:, :, 0]

    # ------------------------------------------------------------------ simulation
    def _on_step_grid(self, t: float) -> float:
        """t [s] rounded up to the plant's step grid (a segment then ends on a plant step, so
        every sample is a new state); a t within 1e-6 steps of the grid is kept as it is."""
        k = t / self.physics.time_step
        return t if abs(k - round(k)) < 1e-6 else float(np.ceil(k) * self.physics.time_step)

    def run_segment(self, p_end: np.ndarray, speed: float, duration: float, on_sample,
                    X_WT_d0: np.ndarray | None = None) -> SegmentLog:
        """Simulate: the setpoint moves from ``X_WT_d0`` (its origin; its rotation is the
        orientation setpoint; default: the current tool pose, all in the controller's view) to
        ``p_end`` at ``speed``, for ``duration`` rounded up to whole plant steps;
        ``on_sample(t, w_true, q, p_WT_true, log)`` runs after every plant step and returns a
        stop string (ends the segment) or None. Raises :class:`SimulationError` on a NaN state
        or when the wall-clock guard is exceeded (the log so far: the error's ``log``)."""
        from pydrake.systems.framework import EventStatus

        log = SegmentLog()
        if not np.all(np.isfinite(self.plant.GetPositionsAndVelocities(self.plant_ctx, self.arm))):
            err = SimulationError("the world state is not finite (NaN) before a segment; the "
                                  "previous segment diverged: rebuild the adapter")
            err.log = log
            raise err
        if self._resync:
            self.simulator.Initialize()
            self._resync = False
        X0 = self.X_WT_ctrl() if X_WT_d0 is None else np.asarray(X_WT_d0, float)
        t_start = self.root.get_time()
        self.controller.set_plan(X0, np.asarray(p_end, float), speed, t_start)
        wall0 = time.perf_counter()
        plant, pctx, arm = self.plant, self.plant_ctx, self.arm
        W, T = self.plant.world_frame(), self.T

        def monitor(root):
            x = plant.GetPositionsAndVelocities(pctx, arm)
            if not np.isfinite(x).all():
                log.failure = "the simulation diverged (NaN state)"
                return EventStatus.ReachedTermination(self.diagram, log.failure)
            if time.perf_counter() - wall0 > self.wall_clock_limit:
                log.failure = f"wall-clock guard: segment ran over {self.wall_clock_limit} s"
                return EventStatus.ReachedTermination(self.diagram, log.failure)
            w = self.true_wrench()
            if not np.isfinite(w).all():
                log.failure = "the simulation diverged (non-finite contact wrench)"
                return EventStatus.ReachedTermination(self.diagram, log.failure)
            p = plant.CalcRelativeTransform(pctx, W, T).translation()
            stop = on_sample(root.get_time(), w, x[:7], p, log)
            if stop:
                log.stop = stop
                return EventStatus.ReachedTermination(self.diagram, stop)
            return EventStatus.DidNothing()

        self.simulator.set_monitor(monitor)
        try:
            self.simulator.AdvanceTo(self._on_step_grid(t_start + duration))
        except RuntimeError as e:
            log.failure = f"Drake failed: {e}"
            self._resync = True
        finally:
            self.simulator.clear_monitor()
        if log.failure:
            fix = ("raise world.wall_clock_limit" if "wall-clock" in log.failure else
                   "reduce world.physics.time_step or contact_stiffness; rebuild the adapter")
            err = SimulationError(f"{log.failure} (at t = {self.root.get_time():.3f} s); {fix}")
            err.log = log
            raise err
        return log


def _fixed_frame(name, parent, X):
    from pydrake.multibody.tree import FixedOffsetFrame

    return FixedOffsetFrame(name, parent, X)


def _cylinder(r, h):
    from pydrake.geometry import Cylinder

    return Cylinder(r, h)


def peg_piece_vertices(poly: np.ndarray, profile, length: float, edge_break: float
                        ) -> np.ndarray:
    """Vertices (k, 3) in T of one convex peg piece from z = 0 to ``length``; with an edge
    break c > 0 its bottom face is the piece within the profile eroded by c (a 45° chamfer on
    the peg's outer bottom edge: full section from z = c)."""
    top = np.c_[poly, np.full(len(poly), length)]
    if edge_break <= 0:
        return np.vstack([np.c_[poly, np.zeros(len(poly))], top])
    from shapely.geometry import Polygon

    hull = Polygon(poly).intersection(profile.buffer(-edge_break, join_style=2)).convex_hull
    if hull.geom_type != "Polygon":  # a piece thinner than the edge break: keep it sharp
        return np.vstack([np.c_[poly, np.zeros(len(poly))], top])
    ring = np.asarray(hull.exterior.coords, float)[:-1, :2]
    return np.vstack([np.c_[ring, np.zeros(len(ring))],
                      np.c_[poly, np.full(len(poly), edge_break)], top])


def _hull_obj(verts: np.ndarray) -> str:
    import trimesh

    m = trimesh.convex.convex_hull(verts)
    lines = [f"v {a:.9g} {b:.9g} {c:.9g}" for a, b, c in m.vertices]
    lines += [f"f {i + 1} {j + 1} {k + 1}" for i, j, k in m.faces]
    return "\n".join(lines) + "\n"
