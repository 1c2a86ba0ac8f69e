"""Profile depth renderer: ray casting against the extruded pocket profile, no triangles.

The hole block is a box footprint (|x| <= hx, |y| <= hy in O) of height H on the table, with
the pocket profile P extruded from the top face z = 0 down to the floor z = -d (frame O). A
planar hypothesis (x, y, θ) moves it by a rotation about z and a translation, which keeps every
horizontal plane, so for each pixel ray (fixed in W for one camera) the camera depths of the
planes z = 0 (top), z = -d (floor) and z = -H (table) are per-pixel constants, and only *where*
the ray crosses them in O depends on the hypothesis. Per (hypothesis, pixel):

- the top-plane crossing q0 (in O) outside the footprint box: the table (background), unless
  the ray enters the box through an outer wall before reaching the table (slab test of the
  segment q0 -> table crossing, exact);
- q0 in the box and outside P: the top face;
- q0 in P: the floor, unless the ray leaves P before reaching the floor level: a pocket wall,
  found by 2-D sphere tracing along the segment q0 -> floor crossing with a bilinear raster of
  P's Euclidean signed distance (``resolution`` m a cell; converged to ``tolerance`` m).

The dense part (every pair) is a rotation, a box test and one nearest-cell raster lookup; the
pairs near a boundary (pocket walls, outer walls, |signed distance| < one cell) are resolved
sparsely. Pixels showing the top, floor or background score a per-pixel constant; the walls'
scores are computed per pair; the peg occluder is composited per pixel (min depth) exactly as
the likelihood's NumPy path does. Two backends give the same depths: ``numba`` (default;
compiled kernels of :mod:`.profile_kernels`, fused scoring without images, hypotheses on
numba's threads with ``parallel``) and ``numpy`` (vectorised over (hypothesis, pixel) chunks;
``render_scores`` sums the constant classes by matrix products of the hit masks with
per-pixel score vectors plus sparse wall corrections).

Limits (refused with a :class:`~bctoolkit.core.errors.ConfigError`): no rim chamfer
(``geometry.chamfer`` > 0), no ``hole_mesh_file``; the camera must be above the block's top
face (``ObservationError`` otherwise: use ``renderer: batched``). Depths outside
[near, far] show the background, and the near/far clip otherwise follows the batched renderer
only approximately (a block closer than ``near`` is not cut open).
"""

from __future__ import annotations

from functools import partial
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.errors import ConfigError, NotAvailableError, ObservationError
from bctoolkit.core.registry import register
from bctoolkit.sim.render.base import DepthRendererBase, RendererConfig, stable_pixel_scores

__all__ = ["ProfileRenderer", "pocket_sdf_raster"]


_SDF_CACHE: dict = {}  # (polygon WKB, resolution, margin) -> raster; the model's few pockets


def pocket_sdf_raster(polygon, resolution: float, margin: float):
    """(sdf (ny, nx) float64, origin (x0, y0), resolution): Euclidean signed distance [m] to
    ``polygon`` (negative inside) at the nodes x0 + i h, y0 + j h of a grid covering its
    bounds grown by ``margin``; computed once per polygon and grid per process (a copy)."""
    key = (polygon.wkb, float(resolution), float(margin))
    if key not in _SDF_CACHE:
        if len(_SDF_CACHE) >= 16:
            _SDF_CACHE.pop(next(iter(_SDF_CACHE)))
        _SDF_CACHE[key] = _sdf_raster(polygon, float(resolution), float(margin))
    sdf, origin, h = _SDF_CACHE[key]
    return sdf.copy(), origin, h


def _sdf_raster(polygon, resolution: float, margin: float):
    import shapely

    x0, y0, x1, y1 = polygon.bounds
    x0, y0, x1, y1 = x0 - margin, y0 - margin, x1 + margin, y1 + margin
    nx = int(np.ceil((x1 - x0) / resolution)) + 1
    ny = int(np.ceil((y1 - y0) / resolution)) + 1
    gx = x0 + resolution * np.arange(nx)
    gy = y0 + resolution * np.arange(ny)
    X, Y = np.meshgrid(gx, gy)
    pts = shapely.points(X.ravel(), Y.ravel())
    shapely.prepare(polygon)
    dist = shapely.distance(polygon.boundary, pts)
    inside = shapely.contains_xy(polygon, X.ravel(), Y.ravel())
    sdf = np.where(inside, -dist, dist).reshape(ny, nx)
    return sdf, (float(x0), float(y0)), float(resolution)


def _stable_scores(o, r, A: float, inv_b: float, c: float) -> np.ndarray:
    """Eq. 7 per pixel in float32, the depth likelihood's stable form: o observed (0 =
    missing), r rendered (0 = no return); either missing -> c."""
    o = np.asarray(o, dtype=np.float32)
    r = np.asarray(r, dtype=np.float32)
    s = stable_pixel_scores(o, r, A, inv_b, c)
    return np.where((o > 0) & (r > 0), s, np.float32(c))


def _composite(depth, occ):
    """Per-pixel min with 0 = no return (the likelihood's peg compositing)."""
    if occ is None:
        return depth
    front = (occ > 0) & ((depth <= 0) | (occ < depth))
    return np.where(front, occ, depth).astype(np.float32)


@register("renderer", "profile")
class ProfileRenderer(DepthRendererBase):
    """Ray casting against the extruded profile (see the module docstring)."""

    class Config(RendererConfig):
        kind: Literal["profile"] = "profile"
        resolution: float = Field(1e-4, gt=0, le=2e-3,
                                  description="cell of the pocket signed-distance raster, m")
        tolerance: float = Field(1e-5, gt=0, le=1e-3, description="pocket-wall hit tolerance "
                                 "(horizontal, m) of the sphere tracing")
        max_steps: int = Field(48, ge=4, le=1000, description="sphere-tracing steps per ray")
        chunk_elements: int = Field(1 << 16, ge=1 << 10, description="(hypothesis, pixel) "
                                    "pairs per dense chunk (numpy backend)")
        backend: Literal["numba", "numpy"] = Field(
            "numba", description="numba: compiled per-pixel kernels (cached on disk); numpy: "
            "the vectorised reference implementation")
        parallel: bool = Field(True, description="numba backend: spread the hypotheses over "
                               "numba's threads (false: one thread)")

    def __init__(self, cfg, task):
        super().__init__(cfg, task)
        g = self.geometry
        if getattr(g, "chamfer", 0.0) > 0:
            raise ConfigError(f"renderer 'profile' does not model the rim chamfer (geometry "
                              f"{g.name}: chamfer {g.chamfer} m); use renderer: batched")
        if getattr(getattr(g, "cfg", None), "hole_mesh_file", None):
            raise ConfigError("renderer 'profile' renders the profile geometry, not "
                              "geometry.hole_mesh_file; use renderer: batched")
        x0, y0, x1, y1 = g.block_footprint.bounds
        if abs(x0 + x1) > 1e-12 or abs(y0 + y1) > 1e-12:
            raise ConfigError("renderer 'profile': the block footprint must be a box centred "
                              "on the pocket axis")
        self._half = np.array([x1, y1])
        self._H = float(g.block_height)
        self._d = float(g.pocket_depth)
        h = float(cfg.resolution)
        sdf, (ox, oy), _ = pocket_sdf_raster(g.pocket_profile, h, 4 * h)
        self._sdf = sdf
        self._sdf_flat = np.ascontiguousarray(sdf).ravel()
        self._sdf32 = np.ascontiguousarray(sdf, dtype=np.float32).ravel()
        self._org = np.array([ox, oy])
        self._h = h
        self._geo = np.array([x1, y1, ox, oy, 1.0 / h, h, cfg.tolerance, cfg.max_steps])
        self._kernels = None
        if cfg.backend == "numba":
            try:
                from bctoolkit.sim.render import profile_kernels
            except ImportError as e:  # pragma: no cover - numba is a dependency
                raise NotAvailableError(f"renderer 'profile' backend 'numba' needs numba ({e}); "
                                        "pip install numba, or set backend: numpy") from e
            self._kernels = profile_kernels

    # ------------------------------------------------------------------ per camera
    def _on_camera(self) -> None:
        """Pixel rays in W and the per-pixel constants of the current window."""
        if self.X_WC[2, 3] <= self.hole_z:
            raise ObservationError(
                f"renderer 'profile': camera height {self.X_WC[2, 3]:.3f} m is not above the "
                f"block top ({self.hole_z:.3f} m); use renderer: batched")
        K = self.render_intrinsics
        v, u = np.mgrid[0:K.height, 0:K.width].astype(np.float64)
        d_C = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], -1)
        d_W = d_C.reshape(-1, 3) @ self.X_WC[:3, :3].T  # t = camera depth (d_C.z = 1)
        o = self.X_WC[:3, 3]
        down = d_W[:, 2] < -1e-12
        dz = np.where(down, d_W[:, 2], -1.0)

        def t_at(z):  # camera depth of the plane z (W) along each ray
            return (z - o[2]) / dz

        self._down = down
        self._t_top = t_at(self.hole_z)
        self._t_floor = t_at(self.hole_z - self._d)
        self._t_table = t_at(0.0)
        self._ref = self.task.bounds.lo[:2] * 0.5 + self.task.bounds.hi[:2] * 0.5
        q0 = o[:2] + self._t_top[:, None] * d_W[:, :2] - self._ref  # top crossing, W - ref
        self._q0 = q0
        self._dq_floor = (self._t_floor - self._t_top)[:, None] * d_W[:, :2]
        self._dq_table = (self._t_table - self._t_top)[:, None] * d_W[:, :2]
        self._L_floor = np.hypot(*self._dq_floor.T)  # horizontal travel down to the floor
        self._L_table = np.hypot(*self._dq_table.T)
        self._q0_32 = np.where(down[:, None], q0, 1e3).astype(np.float32)  # up rays: far away
        cut = np.where(down, self._L_floor + self._h, 0.0)
        self._floor_cut = (-cut).astype(np.float32)  # s < this: surely the floor
        self._dqT_32 = np.where(down[:, None], self._dq_table, 0.0).astype(np.float32)
        bg = self.background().ravel().astype(np.float32)
        ok = (self._t_top >= self.cfg.near) & (self._t_top <= self.cfg.far) & down
        self._d_top = np.where(ok, self._t_top, bg).astype(np.float32)
        ok = (self._t_floor >= self.cfg.near) & (self._t_floor <= self.cfg.far) & down
        self._d_floor = np.where(ok, self._t_floor, bg).astype(np.float32)
        self._bg = bg
        cam = np.stack([  # rising rays: far away, never cross the block
            *np.where(down[:, None], q0, 1e3).T, *self._dq_floor.T,
            *np.where(down[:, None], self._dq_table, 0.0).T, self._L_floor,
            self._t_top, self._t_floor, self._t_table, down.astype(np.float64), bg])
        self._pad = -len(bg) % 64  # the kernels take blocks of 64 pixels
        pad = np.zeros((12, self._pad))
        pad[:2] = 1e3
        self._cam = np.ascontiguousarray(np.concatenate([cam, pad], axis=1))
        self._clip_nf = np.array([self.cfg.near, self.cfg.far])

    # ------------------------------------------------------------------ classification
    def _dense(self, poses: np.ndarray):
        """Dense pass on (n, P) pairs: (inbox, floor, pocket candidates (i, p), outer-wall
        candidates (i, p)). inbox: the top-plane crossing lies in the footprint box; floor:
        surely the pocket floor (deep in P, no wall within reach)."""
        c = np.cos(poses[:, 2]).astype(np.float32)[:, None]
        s = np.sin(poses[:, 2]).astype(np.float32)[:, None]
        rel = poses[:, :2] - self._ref
        X, Y = self._q0_32[None, :, 0], self._q0_32[None, :, 1]
        ux = (np.cos(poses[:, 2]) * rel[:, 0] + np.sin(poses[:, 2]) * rel[:, 1])
        uy = (-np.sin(poses[:, 2]) * rel[:, 0] + np.cos(poses[:, 2]) * rel[:, 1])
        qx = X * c
        qx += Y * s
        qx -= ux.astype(np.float32)[:, None]
        qy = Y * c
        qy -= X * s
        qy -= uy.astype(np.float32)[:, None]
        inbox, walls = self._box_test(qx, qy, c, s)
        sd = self._lookup_nearest(qx, qy)
        floor = sd < self._floor_cut
        floor &= inbox
        cand = sd < np.float32(self._h)
        cand &= inbox
        cand ^= floor
        return inbox, floor, np.nonzero(cand), walls

    def _box_test(self, qx, qy, c, s):
        """(inbox (n, P), outer-wall candidates (i, p)): the top crossing in the footprint
        box; the segment top -> table crossing may enter the box (its table end is inside, or
        both ends are outside but it spans a corner: its x and y extents reach the box)."""
        hx, hy = np.float32(self._half[0]), np.float32(self._half[1])
        ax = np.abs(qx) - hx
        ay = np.abs(qy) - hy
        inbox = np.maximum(ax, ay) <= 0
        DX, DY = self._dqT_32[None, :, 0], self._dqT_32[None, :, 1]
        t = qx + DX * c
        t += DY * s
        axT = np.abs(t, out=t)
        axT -= hx
        t = qy + DY * c
        t -= DX * s
        ayT = np.abs(t, out=t)
        ayT -= hy
        spans = np.minimum(ax, axT, out=ax) <= 0
        spans &= np.minimum(ay, ayT, out=ay) <= 0
        return inbox, np.nonzero(spans ^ inbox)

    def _lookup_nearest(self, qx, qy):
        """Nearest-node signed distance (float32) at (qx, qy) in O (clipped to the raster,
        whose border is outside P)."""
        ny, nx = self._sdf.shape
        inv = np.float32(1.0 / self._h)
        fx = qx - np.float32(self._org[0])
        fx *= inv
        fx += np.float32(0.5)
        np.clip(fx, 0, nx - 1, out=fx)
        fy = qy - np.float32(self._org[1])
        fy *= inv
        fy += np.float32(0.5)
        np.clip(fy, 0, ny - 1, out=fy)
        idx = fy.astype(np.int32)
        idx *= nx
        idx += fx.astype(np.int32)
        return np.take(self._sdf32, idx)

    def _bilinear(self, q: np.ndarray) -> np.ndarray:
        """Bilinear signed distance at points q (M, 2) in O (float64)."""
        ny, nx = self._sdf.shape
        f = (q - self._org) * (1.0 / self._h)
        fx = np.minimum(np.maximum(f[:, 0], 0.0), nx - 1.000001)
        fy = np.minimum(np.maximum(f[:, 1], 0.0), ny - 1.000001)
        ix, iy = fx.astype(np.int64), fy.astype(np.int64)
        wx, wy = fx - ix, fy - iy
        S = self._sdf_flat
        k = iy * nx + ix
        a, b = S.take(k), S.take(k + 1)
        top = a + (b - a) * wx
        k += nx
        a, b = S.take(k), S.take(k + 1)
        bot = a + (b - a) * wx
        return top + (bot - top) * wy

    def _to_O(self, poses, i, vec_W):
        """Rotate (M, 2) W vectors by -θ_i."""
        th = poses[i, 2]
        c, s = np.cos(th), np.sin(th)
        return np.stack([c * vec_W[:, 0] + s * vec_W[:, 1], -s * vec_W[:, 0] + c * vec_W[:, 1]],
                        axis=1)

    def _q0_O(self, poses, i, p):
        """Top-plane crossings (M, 2) in O, float64."""
        return self._to_O(poses, i, self._q0[p] - (poses[i, :2] - self._ref))

    def _pocket_depths(self, poses, i, p) -> np.ndarray:
        """Depths (M,) float32 of pocket candidates: top face (crossing outside P), floor, or
        the first pocket wall along the ray (sphere tracing on the signed-distance raster)."""
        q0 = self._q0_O(poses, i, p)
        dq = self._to_O(poses, i, self._dq_floor[p])
        L = np.maximum(self._L_floor[p], 1e-12)
        tau = np.zeros(len(p))
        s = self._bilinear(q0)
        out_top = s >= 0
        active = np.flatnonzero(~out_top)
        sa, q0a, dqa, La = s[active], q0[active], dq[active], L[active]
        tol = self.cfg.tolerance
        for _ in range(self.cfg.max_steps):  # sphere tracing on the compacted active set
            if not len(active):
                break
            ta = np.minimum(tau[active] - sa / La, 1.0)
            tau[active] = ta
            keep = ta < 1.0
            if not keep.all():
                active, ta, q0a, dqa, La = (active[keep], ta[keep], q0a[keep], dqa[keep],
                                            La[keep])
            sa = self._bilinear(q0a + ta[:, None] * dqa)
            keep = sa < -tol
            if not keep.all():
                active, sa, q0a, dqa, La = (active[keep], sa[keep], q0a[keep], dqa[keep],
                                            La[keep])
        t = self._t_top[p] + tau * (self._t_floor[p] - self._t_top[p])
        depth = np.where(tau >= 1.0, self._d_floor[p], self._clip(t, p))
        return np.where(out_top, self._d_top[p], depth).astype(np.float32)

    def _wall_depths(self, poses, i, p):
        """(hit (M,) bool, depths (M,) float32) of outer-wall candidates: where the segment
        from the top crossing to the table crossing enters the footprint box."""
        q0 = self._q0_O(poses, i, p)
        dq = self._to_O(poses, i, self._dq_table[p])
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / np.where(np.abs(dq) > 1e-15, dq, 1e-15)
            t1 = (-self._half - q0) * inv
            t2 = (self._half - q0) * inv
        lo = np.minimum(t1, t2).max(axis=1)
        hi = np.maximum(t1, t2).min(axis=1)
        hit = (lo <= hi) & (lo >= 0.0) & (lo <= 1.0) & self._down[p]
        t = self._t_top[p] + lo * (self._t_table[p] - self._t_top[p])
        return hit, self._clip(t, p).astype(np.float32)

    def _clip(self, t, p):
        ok = (t >= self.cfg.near) & (t <= self.cfg.far)
        return np.where(ok, t, self._bg[p])

    def _passes(self, poses, dense_fn):
        """Dense pass chunk by chunk (``dense_fn(start, inbox, floor)`` consumes each chunk's
        masks), then the sparse candidates of all chunks at once: (pocket (i, p, depth), outer
        walls (i, p, depth) of the hits), i global hypothesis indices."""
        n = max(1, self.cfg.chunk_elements // max(1, len(self._bg)))
        ci, cp, wi, wp = [], [], [], []
        for s0 in range(0, len(poses), n):
            inbox, floor, (ic, pc), (iw, pw) = self._dense(poses[s0:s0 + n])
            dense_fn(s0, inbox, floor)
            ci.append(ic + s0)
            cp.append(pc)
            wi.append(iw + s0)
            wp.append(pw)
        ic, pc = np.concatenate(ci), np.concatenate(cp)
        iw, pw = np.concatenate(wi), np.concatenate(wp)
        dc = self._pocket_depths(poses, ic, pc)
        hit, dw = self._wall_depths(poses, iw, pw)
        return (ic, pc, dc), (iw[hit], pw[hit], dw[hit])

    # ------------------------------------------------------------------ interface
    def render(self, poses) -> np.ndarray:
        """(N, 3) planar hole poses -> (N, h, w) float32 camera-frame depth [m], 0 = no return
        (table composited behind the block as in the batched renderer)."""
        poses = self._check(poses)
        h, w = self.shape
        out = np.empty((len(poses), h * w), dtype=np.float32)
        if self._kernels is not None:
            P = np.ascontiguousarray(poses, dtype=np.float64)
            self._kernels.render_kernel(P, self._ref, self._cam, self._sdf, self._geo,
                                        self._clip_nf, self._d_top, self._d_floor, out)
            return out.reshape(len(poses), h, w)

        def dense(s0, inbox, floor):
            o = out[s0:s0 + len(inbox)]
            np.copyto(o, np.where(inbox, self._d_top, self._bg))
            np.copyto(o, np.broadcast_to(self._d_floor, o.shape), where=floor)

        for i, p, d in self._passes(poses, dense):
            out[i, p] = d
        return out.reshape(len(poses), h, w)

    def render_scores(self, poses, obs_window: np.ndarray, bg_scores: np.ndarray,
                      A: float, inv_b: float, c: float,
                      occluder: np.ndarray | None = None) -> np.ndarray:
        """Σ over the window of the Eq. 7 pixel score (the batched renderer's contract): the
        top/floor/background pixels by matrix products with per-pixel score vectors, the
        walls by sparse corrections; the occluder (h, w) composited per pixel."""
        poses = self._check(poses)
        hw = self.shape
        obs = np.ascontiguousarray(obs_window, dtype=np.float32).ravel()
        bg_s = np.ascontiguousarray(bg_scores, dtype=np.float32).ravel()
        if obs.size != bg_s.size or obs.size != hw[0] * hw[1]:
            raise ValueError(f"render_scores: obs_window and bg_scores must be {hw}")
        occ = None
        if occluder is not None:
            occ = np.asarray(occluder, dtype=np.float32)
            if occ.shape != hw:
                raise ValueError(f"render_scores: occluder must be {hw}, got {occ.shape}")
            occ = occ.ravel() if np.any(occ > 0) else None

        def score(d, p=None):
            o = obs if p is None else obs[p]
            q = occ if occ is None or p is None else occ[p]
            return _stable_scores(o, _composite(d, q), A, inv_b, c)

        s_top = score(self._d_top)
        if self._kernels is not None:
            return self._numba_scores(poses, obs, occ, bg_s, s_top, score(self._d_floor),
                                      (A, inv_b, c))
        v_top = (s_top - bg_s).astype(np.float32)
        v_floor = (score(self._d_floor) - s_top).astype(np.float32)
        N = len(poses)
        out = np.empty(N, dtype=np.float64)

        def dense(s0, inbox, floor):
            tot = inbox.astype(np.float32) @ v_top
            tot += floor.astype(np.float32) @ v_floor
            out[s0:s0 + len(inbox)] = tot

        (ic, pc, dc), (iw, pw, dw) = self._passes(poses, dense)
        out += np.bincount(ic, (score(dc, pc) - s_top[pc]).astype(np.float64), minlength=N)
        out += np.bincount(iw, (score(dw, pw) - bg_s[pw]).astype(np.float64), minlength=N)
        return out + float(np.sum(bg_s, dtype=np.float64))

    def _numba_scores(self, poses, obs, occ, bg_s, s_top, s_floor, Abc) -> np.ndarray:
        """(N,) window sums by the compiled kernel: per-pixel constant scores for background,
        top and floor, the eq. 7 score computed in the kernel for the walls."""
        A, inv_b, c = Abc
        padded = partial(np.pad, pad_width=(0, self._pad))
        s_const = np.ascontiguousarray(np.stack([padded(v) for v in (bg_s, s_top, s_floor)]),
                                       dtype=np.float64)
        obs = padded(obs)
        occ = padded(np.zeros_like(obs) if occ is None else occ).astype(np.float32)
        consts = np.array([A - c, -inv_b, c], dtype=np.float32)
        P = np.ascontiguousarray(poses, dtype=np.float64)
        out = np.empty(len(P), dtype=np.float64)
        k = self._kernels
        kernel = k.score_kernel if self.cfg.parallel else k.score_kernel_serial
        kernel(P, self._ref, self._cam, self._sdf, self._geo, self._clip_nf, s_const, obs, occ,
               consts, out)
        return out
