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
