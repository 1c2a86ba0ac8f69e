import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")


# ---- contact-likelihood test task (shared by the contact evidence/likelihood/model tests) ----
def make_contact_task(kind="rectangle_teeth", **geom):
    """A small task for the contact tests: geometry ``kind`` (with ``geom`` overrides), prior
    ±15 mm about (0.55, 0, 0), a 32x32 wrist camera 8 cm above and 6 cm behind the tool tip."""
    import numpy as np

    from bctoolkit.core.actions import PoseBounds
    from bctoolkit.core.config import build
    from bctoolkit.core.observations import CameraIntrinsics
    from bctoolkit.core.task import TaskModel

    g = build("geometry", {"kind": kind, **geom})
    bounds = PoseBounds.around([0.55, 0.0, 0.0], 0.015)
    X_TC = np.eye(4)
    X_TC[:3, 3] = [0.0, -0.06, 0.08]
    return TaskModel(g, bounds, CameraIntrinsics.from_fov(32, 32, 0.6), X_TC,
                     np.array([0.55, 0.0, 0.0]), 0.01, 0.02, 5.0, 0.02, 0.12)
# ---- end of contact-likelihood test task ----

# ----------------------------------------------------------------------------- baselines (base)
# Shared by tests/test_icp.py, test_icp_foundationpose.py, test_ukf.py, test_factor_graph.py.
def make_baseline_task(geometry=None, half_xy=0.015, half_theta=None, center=(0.55, 0.0, 0.0)):
    """The default scenario's nominal task (as ``TaskModel.from_config`` builds it) on
    ``geometry`` (default: the asymmetric ``rectangle_teeth`` plugin), with a 64 × 64 camera;
    prior support ±half_xy [m] and ±half_theta [rad] (default π: full yaw) around center."""
    import math

    import numpy as np

    from bctoolkit.core.actions import PoseBounds
    from bctoolkit.core.config import build
    from bctoolkit.core.observations import CameraIntrinsics
    from bctoolkit.core.task import TaskModel, look_at

    half_theta = math.pi if half_theta is None else half_theta
    g = geometry if geometry is not None else build("geometry", {"kind": "rectangle_teeth"})
    bounds = PoseBounds.around(center, half_xy, half_theta)
    p_TC, look = np.array([0.0, -0.06, 0.08]), np.array([0.0, 0.0, -0.12])
    X_TC = np.eye(4)
    X_TC[:3, 3] = p_TC
    X_TC[:3, :3] = look_at(p_TC, look)
    return TaskModel(g, bounds, CameraIntrinsics.from_fov(64, 64, 0.6), X_TC, bounds.center,
                     0.01, 0.02, 5.0, 0.02, 0.12)


def surface_contact_evidence(task, pose, n, rng, scores=None):
    """ContactEvidence of n points sampled on the top face/rim of the hole model (those a
    probe from above can touch) at the planar pose ``pose``, in W; scores default to 1."""
    import numpy as np

    from bctoolkit.core.observations import ContactEvidence
    from bctoolkit.core.pose import to_se3

    p_O, _ = task.geometry.sample_hole_surface(10 * n + 40, rng)
    p_O = p_O[p_O[:, 2] > -0.01][:n]
    X = to_se3(np.asarray(pose), task.hole_z)
    p_W = p_O @ X[:3, :3].T + X[:3, 3]
    sc = np.ones(len(p_W)) if scores is None else scores
    return ContactEvidence(p_W, sc, True, task.hole_z, np.eye(4)[None])
# ----------------------------------------------------------------------------- end baselines (base)
