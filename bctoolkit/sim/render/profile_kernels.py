"""Compiled (numba) per-pixel kernels of the profile ray caster (:mod:`.profile`).

One (hypothesis, pixel) pair at a time, in frame O of the hypothesis: the top-plane crossing
q = R(θ)ᵀ (q0 - (x, y)), a box test against the footprint, one nearest-node lookup in the
pocket's signed-distance raster, and only near a boundary the exact part (sphere tracing to a
pocket wall, slab test for an outer wall). :func:`pair_class` is that classification;
:func:`render_kernel` writes depths, :func:`score_kernel` sums the eq. 7 pixel score
(:func:`stable_pixel_score`, the scalar form of ``base.stable_pixel_scores``) over the window
without storing an image. Kernels are compiled on first use and cached on disk (``cache=True``:
``__pycache__`` beside this file, or numba's user cache directory when that is read-only).

Array arguments (one camera window of P pixels, float64 unless noted):

- ``cam`` (12, P): rows q0x, q0y (top crossing, W minus ``ref``), dqFx, dqFy (top -> floor
  crossing), dqTx, dqTy (top -> table crossing), L_floor (horizontal length top -> floor),
  t_top, t_floor, t_table (camera depths of the planes), down (1.0 where the ray descends),
  bg (background depth);
- ``geo`` (8,): hx, hy, raster origin x0, y0, 1/cell, cell, tolerance, max_steps;
- ``clip`` (2,): near, far.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = ["BACKGROUND", "TOP", "FLOOR", "DEPTH", "pair_class", "pose_terms", "render_kernel",
           "score_kernel", "score_kernel_serial", "stable_pixel_score", "pairwise_score_kernel",
           "pairwise_score_kernel_direct", "score_table"]

BACKGROUND, TOP, FLOOR, DEPTH = 0, 1, 2, 3  # pair classes; DEPTH: the depth is computed


@njit(cache=True, error_model="numpy", inline="always")
def stable_pixel_score(o, r, A_minus_c, neg_inv_b, c):
    """Eq. 7 pixel score in float32 (all arguments float32): the stable form of
    ``base.stable_pixel_scores``, with c where either depth is missing (<= 0)."""
    if not (o > 0 and r > 0):
        return c
    t = abs(o - r) * neg_inv_b + A_minus_c
    s = max(t, np.float32(0.0)) + np.log1p(np.exp(-abs(t)))
    return s + c


@njit(cache=True, error_model="numpy", inline="always")
def _nearest(sdf, x0, y0, inv_h, qx, qy):
    """Nearest-node signed distance [m] at (qx, qy) in O (clipped to the raster)."""
    ny, nx = sdf.shape
    fx = min(max((qx - x0) * inv_h + 0.5, 0.0), nx - 1.0)
    fy = min(max((qy - y0) * inv_h + 0.5, 0.0), ny - 1.0)
    return sdf[int(fy), int(fx)]


@njit(cache=True, error_model="numpy", inline="always")
def _bilinear(sdf, x0, y0, inv_h, qx, qy):
    """Bilinear signed distance [m] at (qx, qy) in O (clipped to the raster)."""
    ny, nx = sdf.shape
    fx = min(max((qx - x0) * inv_h, 0.0), nx - 1.000001)
    fy = min(max((qy - y0) * inv_h, 0.0), ny - 1.000001)
    ix, iy = int(fx), int(fy)
    wx, wy = fx - ix, fy - iy
    a, b = sdf[iy, ix], sdf[iy, ix + 1]
    top = a + (b - a) * wx
    a, b = sdf[iy + 1, ix], sdf[iy + 1, ix + 1]
    bot = a + (b - a) * wx
    return top + (bot - top) * wy


@njit(cache=True, error_model="numpy", inline="always")
def _clipped(t, near, far, bg):
    """t inside [near, far], else the background depth bg."""
    if t < near or t > far:
        return bg
    return t


@njit(cache=True, error_model="numpy")
def _pocket(qx, qy, c, s, p, cam, sdf, geo, clip):
    """(class, depth) of a ray whose top crossing (qx, qy) in O is inside the footprint box:
    top face, floor, or the first pocket wall (sphere tracing on the bilinear raster)."""
    x0, y0, inv_h, h, tol = geo[2], geo[3], geo[4], geo[5], geo[6]
    sd = _nearest(sdf, x0, y0, inv_h, qx, qy)
    L = cam[6, p]
    if sd >= h:
        return TOP, 0.0
    if sd < -(L + h):
        return FLOOR, 0.0
    sa = _bilinear(sdf, x0, y0, inv_h, qx, qy)
    if sa >= 0:
        return TOP, 0.0
    dx = c * cam[2, p] + s * cam[3, p]
    dy = -s * cam[2, p] + c * cam[3, p]
    L = max(L, 1e-12)
    tau = 0.0
    for _ in range(int(geo[7])):
        tau = min(tau - sa / L, 1.0)
        if tau >= 1.0:
            return FLOOR, 0.0
        sa = _bilinear(sdf, x0, y0, inv_h, qx + tau * dx, qy + tau * dy)
        if sa >= -tol:
            break
    t = cam[7, p] + tau * (cam[8, p] - cam[7, p])
    return DEPTH, _clipped(t, clip[0], clip[1], cam[11, p])


@njit(cache=True, error_model="numpy")
def _outer_wall(qx, qy, c, s, p, cam, geo, clip):
    """(class, depth) of a ray whose top crossing is outside the box: an outer wall where the
    segment top -> table crossing enters the box (slab test), else the background."""
    hx, hy = geo[0], geo[1]
    dx = c * cam[4, p] + s * cam[5, p]
    dy = -s * cam[4, p] + c * cam[5, p]
    if min(abs(qx), abs(qx + dx)) > hx or min(abs(qy), abs(qy + dy)) > hy:
        return BACKGROUND, 0.0
    if abs(dx) <= 1e-15:
        dx = 1e-15
    if abs(dy) <= 1e-15:
        dy = 1e-15
    ix, iy = 1.0 / dx, 1.0 / dy
    t1, t2 = (-hx - qx) * ix, (hx - qx) * ix
    t3, t4 = (-hy - qy) * iy, (hy - qy) * iy
    lo = max(min(t1, t2), min(t3, t4))
    hi = min(max(t1, t2), max(t3, t4))
    if lo <= hi and 0.0 <= lo <= 1.0:
        t = cam[7, p] + lo * (cam[9, p] - cam[7, p])
        return DEPTH, _clipped(t, clip[0], clip[1], cam[11, p])
    return BACKGROUND, 0.0


@njit(cache=True, error_model="numpy", inline="always")
def pose_terms(pose, ref):
    """(cos θ, sin θ, ux, uy): u = R(θ)ᵀ ((x, y) - ref), so that q = R(θ)ᵀ q0 - u."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rx, ry = pose[0] - ref[0], pose[1] - ref[1]
    return c, s, c * rx + s * ry, -s * rx + c * ry


@njit(cache=True, error_model="numpy", inline="always")
def pair_class(c, s, ux, uy, p, cam, sdf, geo, clip):
    """(class, depth [m]) of pixel p under a planar hole pose given by :func:`pose_terms`:
    BACKGROUND, TOP, FLOOR (per-pixel constants) or DEPTH (the depth, a wall, is returned)."""
    if cam[10, p] <= 0.0:
        return BACKGROUND, 0.0
    qx = c * cam[0, p] + s * cam[1, p] - ux
    qy = -s * cam[0, p] + c * cam[1, p] - uy
    if abs(qx) <= geo[0] and abs(qy) <= geo[1]:
        return _pocket(qx, qy, c, s, p, cam, sdf, geo, clip)
    return _outer_wall(qx, qy, c, s, p, cam, geo, clip)


@njit(cache=True, error_model="numpy", parallel=True)
def render_kernel(poses, ref, cam, sdf, geo, clip, d_top, d_floor, out):
    """Depths out (N, P) float32 [m] of N hypotheses (0 = no return); P <= cam.shape[1]."""
    for i in prange(poses.shape[0]):
        c, s, ux, uy = pose_terms(poses[i], ref)
        for p in range(out.shape[1]):
            k, d = pair_class(c, s, ux, uy, p, cam, sdf, geo, clip)
            if k == BACKGROUND:
                out[i, p] = cam[11, p]
            elif k == TOP:
                out[i, p] = d_top[p]
            elif k == FLOOR:
                out[i, p] = d_floor[p]
            else:
                out[i, p] = d


@njit(cache=True, error_model="numpy", inline="always")
def _wall_score(d, p, obs, occ, consts):
    """Eq. 7 score of a computed depth d at pixel p, the occluder composited (min depth)."""
    r = np.float32(d)
    q = occ[p]
    if q > 0 and (r <= 0 or q < r):
        r = q
    return stable_pixel_score(obs[p], r, consts[0], consts[1], consts[2])


@njit(cache=True, error_model="numpy", fastmath=True)
def _dense_row(c, s, ux, uy, cam, sdf, geo, s_const, masks):
    """Σ_p of the constant score (background, top or floor) of every pixel whose class the
    dense test settles, branch-free (SIMD) over blocks of 64 pixels; bit j of masks[b] marks
    pixel 64 b + j as hard (near a wall: :func:`pair_class` decides it)."""
    hx, hy, x0, y0, inv_h, h = geo[0], geo[1], geo[2], geo[3], geo[4], geo[5]
    ny, nx = sdf.shape
    flat = sdf.ravel()
    q0x, q0y, dtx, dty, L = cam[0], cam[1], cam[4], cam[5], cam[6]
    s_bg, s_top, s_floor = s_const[0], s_const[1], s_const[2]
    acc = 0.0
    for b in range(cam.shape[1] // 64):
        m = np.uint64(0)
        for j in range(64):
            p = b * 64 + j
            qx = c * q0x[p] + s * q0y[p] - ux
            qy = -s * q0x[p] + c * q0y[p] - uy
            ax, ay = abs(qx) - hx, abs(qy) - hy
            inbox = max(ax, ay) <= 0.0
            tx = abs(qx + c * dtx[p] + s * dty[p]) - hx
            ty = abs(qy - s * dtx[p] + c * dty[p]) - hy
            spans = (min(ax, tx) <= 0.0) & (min(ay, ty) <= 0.0)
            fx = min(max((qx - x0) * inv_h + 0.5, 0.0), nx - 1.0)
            fy = min(max((qy - y0) * inv_h + 0.5, 0.0), ny - 1.0)
            sd = flat[np.intp(fy) * nx + np.intp(fx)]
            floor = inbox & (sd < -(L[p] + h))
            top = inbox & (sd >= h)
            bg = ~spans & ~inbox
            m |= np.uint64(~(floor | top | bg)) << np.uint64(j)
            acc += bg * s_bg[p] + top * s_top[p] + floor * s_floor[p]
        masks[b] = m
    return acc


@njit(cache=True, error_model="numpy")
def _hard_pixels(masks, hp):
    """Write the pixel indices of the set bits of masks (bit j of masks[b]: pixel 64 b + j)
    into hp; return their count."""
    n = 0
    for b in range(len(masks)):
        m = masks[b]
        j = b * 64
        while m:
            if m & np.uint64(1):
                hp[n] = j
                n += 1
            m >>= np.uint64(1)
            j += 1
    return n


@njit(cache=True, error_model="numpy")
def _hard_scores(c, s, ux, uy, hp, nh, cam, sdf, geo, clip, s_const, obs, occ, consts, work):
    """Σ of the exact scores of the hard pixels hp[:nh]: outer walls by the slab test, pocket
    rays by sphere tracing (as in :func:`_pocket`) advanced for all of them one step at a
    time, so that the independent rays overlap in the pipeline; work (6, P) scratch."""
    x0, y0, inv_h, tol = geo[2], geo[3], geo[4], geo[6]
    acc, na = 0.0, 0
    for k in range(nh):
        p = hp[k]
        qx = c * cam[0, p] + s * cam[1, p] - ux
        qy = -s * cam[0, p] + c * cam[1, p] - uy
        if cam[10, p] <= 0.0 or not (abs(qx) <= geo[0] and abs(qy) <= geo[1]):
            cls, d = pair_class(c, s, ux, uy, p, cam, sdf, geo, clip)
            acc += _wall_score(d, p, obs, occ, consts) if cls == DEPTH else s_const[cls, p]
            continue
        sa = _bilinear(sdf, x0, y0, inv_h, qx, qy)
        if sa >= 0:
            acc += s_const[TOP, p]
            continue
        work[0, na], work[1, na], work[5, na] = qx, qy, sa
        work[2, na] = c * cam[2, p] + s * cam[3, p]
        work[3, na] = -s * cam[2, p] + c * cam[3, p]
        work[4, na] = 0.0
        hp[na] = p
        na += 1
    for _ in range(int(geo[7])):
        if na == 0:
            break
        keep = 0
        for k in range(na):
            p = hp[k]
            tau = min(work[4, k] - work[5, k] / max(cam[6, p], 1e-12), 1.0)
            if tau >= 1.0:
                acc += s_const[FLOOR, p]
                continue
            sa = _bilinear(sdf, x0, y0, inv_h, work[0, k] + tau * work[2, k],
                           work[1, k] + tau * work[3, k])
            if sa >= -tol:
                acc += _traced_score(tau, p, cam, clip, obs, occ, consts)
                continue
            for r in range(6):
                work[r, keep] = work[r, k]
            work[4, keep], work[5, keep] = tau, sa
            hp[keep] = p
            keep += 1
        na = keep
    for k in range(na):  # out of steps: the wall at the last point
        acc += _traced_score(work[4, k], hp[k], cam, clip, obs, occ, consts)
    return acc


@njit(cache=True, error_model="numpy", inline="always")
def _traced_score(tau, p, cam, clip, obs, occ, consts):
    """Score of the pocket wall found at fraction tau of the way top -> floor crossing."""
    t = cam[7, p] + tau * (cam[8, p] - cam[7, p])
    return _wall_score(_clipped(t, clip[0], clip[1], cam[11, p]), p, obs, occ, consts)


@njit(cache=True, error_model="numpy")
def _score_rows(lo, hi, poses, ref, cam, sdf, geo, clip, s_const, obs, occ, consts, out):
    """Σ_p score of hypotheses lo..hi-1 into out (float64): the dense pass, then the exact
    class of the hard pixels; s_const (3, P) float64: background, top and floor scores (P a
    multiple of 64, padding pixels score 0)."""
    masks = np.empty(cam.shape[1] // 64, dtype=np.uint64)
    hp = np.empty(cam.shape[1], dtype=np.int64)
    work = np.empty((6, cam.shape[1]))
    for i in range(lo, hi):
        c, s, ux, uy = pose_terms(poses[i], ref)
        acc = _dense_row(c, s, ux, uy, cam, sdf, geo, s_const, masks)
        nh = _hard_pixels(masks, hp)
        out[i] = acc + _hard_scores(c, s, ux, uy, hp, nh, cam, sdf, geo, clip, s_const, obs,
                                    occ, consts, work)


@njit(cache=True, error_model="numpy", parallel=True)
def score_kernel(poses, ref, cam, sdf, geo, clip, s_const, obs, occ, consts, out):
    """out (N,) float64: Σ over the window of the eq. 7 pixel score of each hypothesis;
    consts = float32 (A - c, -1/b, c); occ (P,) float32 occluder depth (0 = none)."""
    n = poses.shape[0]
    blocks = max(1, min(n, 64))
    for b in prange(blocks):
        _score_rows(b * n // blocks, (b + 1) * n // blocks, poses, ref, cam, sdf, geo, clip,
                    s_const, obs, occ, consts, out)


@njit(cache=True, error_model="numpy")
def score_kernel_serial(poses, ref, cam, sdf, geo, clip, s_const, obs, occ, consts, out):
    """:func:`score_kernel` on one thread."""
    _score_rows(0, poses.shape[0], poses, ref, cam, sdf, geo, clip, s_const, obs, occ, consts,
                out)


@njit(cache=True, error_model="numpy")
def pairwise_score_kernel_direct(V, consts, out):
    """out[i, j] = Σ_p :func:`stable_pixel_score` (V[i, p] observed, V[j, p] rendered) for
    images V (K, P) float32, ``consts`` (A - c, -1/b, c) float32; float64 sums (K, K). The
    score is symmetric in (o, r), so is out: the upper triangle is computed and mirrored.
    The reference of :func:`pairwise_score_kernel` (one score evaluation per pixel pair)."""
    K, P = V.shape
    Amc, nib, c = consts[0], consts[1], consts[2]
    for i in range(K):
        for j in range(i, K):
            acc = 0.0
            for p in range(P):
                acc += stable_pixel_score(V[i, p], V[j, p], Amc, nib, c)
            out[i, j] = acc
            out[j, i] = acc


@njit(cache=True, error_model="numpy")
def score_table(consts, steps_per_b):
    """s(d) - c of :func:`stable_pixel_score` on the grid d = k h, h = b / ``steps_per_b`` [m],
    up to where s(d) = c in float32 (float32 (n + 1,), last entry repeated), and h."""
    Amc, nib = consts[0], consts[1]
    h = np.float32(-1.0 / nib / steps_per_b)
    n = int((Amc + np.float32(40.0)) * steps_per_b) + 2
    T = np.empty(n + 1, dtype=np.float32)
    for k in range(n):
        t = np.float32(k) * h * nib + Amc
        T[k] = max(t, np.float32(0.0)) + np.log1p(np.exp(-abs(t)))
    T[n] = T[n - 1]
    return T, h


@njit(cache=True, error_model="numpy")
def pairwise_score_kernel(V, consts, out, steps_per_b=512):
    """:func:`pairwise_score_kernel_direct` with the pixel score interpolated linearly in
    |o - r| on :func:`score_table`'s grid: no exp/log per pixel pair, ≤ 1e-6 nats per pixel
    from the direct score (whose own float32 rounding is ~3e-7; tested)."""
    K, P = V.shape
    c = consts[2]
    T, h = score_table(consts, steps_per_b)
    inv_h = np.float32(1.0) / h
    dmax = np.float32(T.shape[0] - 2) * h
    for i in range(K):
        for j in range(i, K):
            acc = 0.0
            for p in range(P):
                o, r = V[i, p], V[j, p]
                if o > 0 and r > 0:
                    d = abs(o - r)
                    if not d < dmax:  # saturated, or inf - inf: the outlier score
                        d = dmax
                    x = d * inv_h
                    k = int(x)
                    acc += T[k] + (x - np.float32(k)) * (T[k + 1] - T[k]) + c
                else:
                    acc += c
            out[i, j] = acc
            out[j, i] = acc
