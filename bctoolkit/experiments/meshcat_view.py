"""A live 3-D view of an episode in Drake's Meshcat (``bctoolkit run --meshcat``).

After each measurement (the episode's observer hook) the view shows, in world frame W:

- ``/bctoolkit/scene``: the Drake world's illustration geometry (iiwa arm, F/T sensor, peg,
  table, hole block at its TRUE pose) at its current configuration, when the world is the
  simulated ``drake_iiwa`` one; for other worlds the hole's model points at the true pose;
- ``/bctoolkit/particles/<step>``: the particle cloud, points (x, y) at the hole height
  coloured by normalised weight (viridis: dark = light, yellow = heavy);
- ``/bctoolkit/probe/<step>``: the chosen probe, a red line down the peg axis at X_WR ∘ a;
- ``/bctoolkit/estimate/<step>`` (blue) and ``/bctoolkit/truth`` (green): the hole's model
  points at the estimate and at the true pose.

Each step's objects are shown and the previous step's hidden, so a Meshcat recording
(``--meshcat-record out.html``: StartRecording, one second per step, PublishRecording, then
StaticHtml) plays the episode back step by step in any browser.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["MeshcatView", "PATHS", "weight_colours"]

ROOT = "/bctoolkit"
PATHS = {k: f"{ROOT}/{k}" for k in ("scene", "particles", "probe", "estimate", "truth")}
_BLUE, _GREEN, _RED = (0.15, 0.35, 0.95, 1.0), (0.1, 0.75, 0.2, 1.0), (0.9, 0.1, 0.1, 1.0)


def weight_colours(w: np.ndarray) -> np.ndarray:
    """(N,) weights -> (N, 3) RGB in [0, 1]: viridis of w / max(w) (yellow = heaviest)."""
    from matplotlib import colormaps

    w = np.asarray(w, dtype=np.float64)
    return colormaps["viridis"](w / max(float(w.max()), 1e-300))[:, :3]


class MeshcatView:
    """Episode observer drawing the belief, probe, estimate and truth in a Meshcat."""

    def __init__(self, task, meshcat=None, max_particles: int = 4000, model_points: int = 400):
        from pydrake.geometry import Meshcat

        self.task = task
        self.meshcat = meshcat if meshcat is not None else Meshcat()
        self.max_particles = int(max_particles)
        self.p_O = np.asarray(task.geometry.model_points(model_points, np.random.default_rng(0)),
                              dtype=np.float64)
        self.step = 0
        self.recording = False
        self.meshcat.Delete(ROOT)
        c = np.r_[task.bounds.center[:2], task.hole_z]
        self.meshcat.SetCameraPose(c + [0.16, -0.26, 0.2], c)  # the block, from the front

    @classmethod
    def for_config(cls, cfg, **kwargs) -> MeshcatView:
        """A view for the task of episode config ``cfg`` on a new Meshcat (localhost)."""
        from bctoolkit.core.task import TaskModel

        return cls(TaskModel.from_config(cfg.scenario), **kwargs)

    @property
    def url(self) -> str:
        return self.meshcat.web_url()

    # ------------------------------------------------------------------ drawing
    def _rgba(self, c):
        from pydrake.geometry import Rgba

        return Rgba(*c)

    def _points(self, path: str, p_W: np.ndarray, rgb: np.ndarray | None, size: float,
                rgba=(1.0, 1.0, 1.0, 1.0)) -> None:
        """A point cloud (N, 3) [m, W], per-point colours (N, 3) in [0, 1] or one ``rgba``."""
        from pydrake.perception import BaseField, Fields, PointCloud

        fields = BaseField.kXYZs | (BaseField.kRGBs if rgb is not None else 0)
        cloud = PointCloud(len(p_W), Fields(fields))
        cloud.mutable_xyzs()[:] = p_W.T
        if rgb is not None:
            cloud.mutable_rgbs()[:] = np.clip(np.round(rgb.T * 255), 0, 255).astype(np.uint8)
        self.meshcat.SetObject(path, cloud, size, self._rgba(rgba))

    def _model_at(self, path: str, pose, rgba) -> None:
        """The hole's model points at planar pose (x, y, θ) (O at the hole height)."""
        X = self.task.X_WO(np.asarray(pose, dtype=np.float64).reshape(1, 3))[0]
        self._points(path, self.p_O @ X[:3, :3].T + X[:3, 3], None, 0.0015, rgba)

    def draw_particles(self, path: str, belief) -> None:
        """Particles (x, y) at the hole height, coloured by weight (viridis)."""
        from bctoolkit.core.belief import ParticleBelief

        if isinstance(belief, ParticleBelief):
            poses, w = belief.poses, belief.weights
        else:  # a Gaussian belief: its samples, equally weighted
            poses = belief.sample(self.max_particles, np.random.default_rng(0))
            w = np.full(len(poses), 1.0 / len(poses))
        keep = np.argsort(-w, kind="stable")[: self.max_particles]
        p = np.c_[poses[keep, :2], np.full(len(keep), self.task.hole_z + 0.002)]
        self._points(path, p, weight_colours(w[keep]), 0.002)

    def draw_probe(self, path: str, action) -> None:
        """The probe a: a red line down the peg axis at X_WR ∘ a, from 5 cm to the block top."""
        from bctoolkit.core.actions import ProbeAction

        x = self.task.probe_tool_pose(ProbeAction.from_array(action))
        z = self.task.hole_z
        self.meshcat.SetLine(path, np.array([[x[0], x[0]], [x[1], x[1]], [z + 0.05, z]]), 4.0,
                             self._rgba(_RED))

    def draw_world(self, world) -> None:
        """The simulated world's illustration geometry at its current configuration, or (any
        other world) nothing: the truth's model points stand for the block."""
        from bctoolkit.sim.adapter import DrakeIiwaAdapter

        if not isinstance(world, DrakeIiwaAdapter):
            return
        from pydrake.geometry import Rgba, Role

        w = world.world
        query = w.scene_graph.get_query_output_port().Eval(w.sg_ctx)
        insp = query.inspector()
        for i, gid in enumerate(insp.GetAllGeometryIds(Role.kIllustration)):
            path = f"{PATHS['scene']}/{i:02d}_{insp.GetName(gid).replace('::', '_')}"
            if not self.meshcat.HasPath(path):
                props = insp.GetIllustrationProperties(gid)
                rgba = props.GetPropertyOrDefault("phong", "diffuse", Rgba(0.8, 0.8, 0.8, 1.0))
                self.meshcat.SetObject(path, insp.GetShape(gid), rgba)
            self.meshcat.SetTransform(path, query.GetPoseInWorld(gid), self._time())

    # ------------------------------------------------------------------ the observer
    def _time(self):
        return float(self.step) if self.recording else None

    def _show_only_this_step(self, names) -> None:
        t = self._time()
        for name in names:
            self.meshcat.SetProperty(f"{PATHS[name]}/{self.step}", "visible", True, t)
            prev = f"{PATHS[name]}/{self.step - 1}"
            if self.step > 0 and self.meshcat.HasPath(prev):
                self.meshcat.SetProperty(prev, "visible", False, t)
        if self.recording and self.step > 0:  # at time 0 nothing of later steps shows
            for name in names:
                self.meshcat.SetProperty(f"{PATHS[name]}/{self.step}", "visible", False, 0.0)

    def __call__(self, *, phase: str, belief, action, estimate, truth, world=None) -> None:
        """Draw one step (the episode's observer hook; see ``run_episode``)."""
        if self.step == 0:
            self._model_at(PATHS["truth"], truth, _GREEN)
        self.draw_world(world)
        names = ["particles", "estimate"]
        self.draw_particles(f"{PATHS['particles']}/{self.step}", belief)
        self._model_at(f"{PATHS['estimate']}/{self.step}", estimate, _BLUE)
        if action is not None:
            self.draw_probe(f"{PATHS['probe']}/{self.step}", action)
            names.append("probe")
        self._show_only_this_step(names)
        self.step += 1

    # ------------------------------------------------------------------ recording
    def start_recording(self) -> None:
        """Record the following steps (one second each) into a Meshcat animation."""
        self.meshcat.StartRecording(frames_per_second=1.0)
        self.recording = True

    def save_recording(self, path) -> Path:
        """Stop recording, publish the animation and write the page as self-contained HTML."""
        out = Path(path)
        if self.recording:
            self.meshcat.StopRecording()
            self.meshcat.PublishRecording()
            self.recording = False
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(self.meshcat.StaticHtml())
        return out
