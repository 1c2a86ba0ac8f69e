"""Cartesian impedance controller of the tool frame T (a Drake ``LeafSystem``).

    τ = Jᵀ [K_r e_R − D_r ω ;  K_p e_p − D_p v]  −  τ_g(q)  +  C(q, v) v
        + (I − Jᵀ J⁺ᵀ) (k_n (q_nom − q) − d_n v)

with J the spatial Jacobian of T's origin in W (Drake order [ω; v]), e_p = p_d − p,
e_R the rotation vector of R_d Rᵀ (in W), D = 2 ζ √(K Λ_ii) with Λ = (J M⁻¹ Jᵀ)⁻¹ the
task-space inertia (evaluated at the start of each motion segment), τ_g Drake's gravity
generalized forces and C v the bias term.

The setpoint is a straight-line plan ``X_WT_d(t)`` from ``p_start`` along ``velocity`` until
``p_end`` with a fixed orientation, set by :meth:`set_plan` between simulation segments.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["make_impedance_controller", "CartesianImpedanceController", "rotation_error"]


def rotation_error(R_d: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) [rad] of R_d Rᵀ (expressed in W)."""
    Re = R_d @ R.T
    w = np.array([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]])
    tr = Re[0, 0] + Re[1, 1] + Re[2, 2]
    if tr > 3.0 - 1e-10:
        return 0.5 * w
    th = np.arccos(min(max(0.5 * (tr - 1.0), -1.0), 1.0))
    if np.pi - th < 1e-6:  # near π: take the axis from the symmetric part
        k = np.sqrt(np.maximum(np.diag(Re) + 1.0, 0.0) / 2.0)
        return th * k
    return th / (2.0 * np.sin(th)) * w


def make_impedance_controller(plant, tool_frame, K_trans, K_rot, zeta, k_null, q_nom):
    """Build the controller system for ``plant`` (must be finalized). Inputs: ``state``
    (q, v); output: ``actuation`` (n_u). The plant must have as many actuators as
    velocities (the arm only)."""
    return CartesianImpedanceController(plant, tool_frame, K_trans, K_rot, zeta, k_null, q_nom)


class CartesianImpedanceController(LeafSystem):
    """The impedance law of the module docstring on the tool frame T of ``plant``, following
    the straight-line plan of :meth:`set_plan`."""

    def __init__(self, plant, tool_frame, K_trans, K_rot, zeta, k_null, q_nom):
        super().__init__()
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        self.plant = plant
        self.ctx = plant.CreateDefaultContext()
        self.T = tool_frame
        self.W = plant.world_frame()
        self.K = np.concatenate([np.full(3, K_rot), np.full(3, K_trans)]).astype(float)
        self.zeta = float(zeta)
        self.k_null = float(k_null)
        self.q_nom = np.asarray(q_nom, dtype=float)
        self.R_d = np.eye(3)
        self.p_start = np.zeros(3)
        self.p_end = np.zeros(3)
        self.vel = np.zeros(3)
        self.t0 = 0.0
        self.t_end = 0.0
        self._zero3 = np.zeros(3)
        self._e = np.empty(6)
        self._d_null = 2.0 * np.sqrt(self.k_null)
        self.D = None
        self.Minv_Lam = None
        self.state_port = self.DeclareVectorInputPort("state", BasicVector(self.nq + self.nv))
        self.DeclareVectorOutputPort("actuation", BasicVector(self.nv), self._calc)

    def set_plan(self, X_WT_start: np.ndarray, p_end: np.ndarray, speed: float, t0: float):
        """Straight line from X_WT_start's origin to p_end at ``speed`` [m/s], from t0."""
        self.R_d = np.asarray(X_WT_start[:3, :3], float).copy()
        self.p_start = np.asarray(X_WT_start[:3, 3], float).copy()
        self.p_end = np.asarray(p_end, float).copy()
        d = self.p_end - self.p_start
        n = np.linalg.norm(d)
        self.vel = d / n * speed if n > 0 else np.zeros(3)
        self.t_end = n / speed if n > 0 and speed > 0 else 0.0
        self.t0 = float(t0)
        self.D = None  # task-space inertia refreshed at the first sample

    def desired(self, t: float):
        """The setpoint p_d (3,) [m, W] and its velocity v_d (3,) [m/s] at time t."""
        dt = t - self.t0
        s = min(max(dt, 0.0), self.t_end)
        return self.p_start + self.vel * s, (self.vel if 0.0 < dt < self.t_end else self._zero3)

    def _refresh_inertia(self, q):
        """Λ, D and the nullspace projector at posture q (held over one segment: the arm
        moves a few cm during a dip, so the task-space inertia barely changes)."""
        pl, ctx = self.plant, self.ctx
        pl.SetPositions(ctx, q)
        pl.SetVelocities(ctx, np.zeros(self.nv))
        J = pl.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, self.T, np.zeros(3),
                                           self.W, self.W)
        Minv = np.linalg.inv(pl.CalcMassMatrix(ctx))
        Lam = np.linalg.inv(J @ Minv @ J.T)
        self.D = 2.0 * self.zeta * np.sqrt(self.K * np.maximum(np.diag(Lam), 1e-9))
        self.Minv_Lam = Minv @ J.T @ Lam  # J_bar = M⁻¹ Jᵀ Λ (dynamically consistent)

    def _calc(self, context, output):
        x = self.state_port.Eval(context)
        pl, ctx = self.plant, self.ctx
        if not np.isfinite(x).all():  # diverged: the simulator's monitor raises
            output.SetFromVector(np.zeros(self.nv))
            return
        q, v = x[:self.nq], x[self.nq:]
        if self.D is None:
            self._refresh_inertia(q)
        pl.SetPositionsAndVelocities(ctx, x)
        X = pl.CalcRelativeTransform(ctx, self.W, self.T)
        J = pl.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, self.T, self._zero3,
                                           self.W, self.W)
        p_d, v_d = self.desired(context.get_time())
        e = self._e
        e[:3] = rotation_error(self.R_d, X.rotation().matrix())
        e[3:] = p_d - X.translation()
        V = J @ v
        V[3:] -= v_d
        tau = J.T @ (self.K * e - self.D * V)
        tau += pl.CalcBiasTerm(ctx) - pl.CalcGravityGeneralizedForces(ctx)
        # nullspace posture term, projected with N = I - Jᵀ J_barᵀ
        tau_n = self.k_null * (self.q_nom - q) - self._d_null * v
        tau += tau_n - J.T @ (self.Minv_Lam.T @ tau_n)
        output.SetFromVector(tau)
