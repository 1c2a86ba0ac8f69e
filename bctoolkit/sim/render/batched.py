"""Batched depth renderer: many pose hypotheses per draw call (moderngl on EGL).

Each hypothesis i is one *instance* of the hole mesh, drawn into its own tile of one large
framebuffer (tile (col, row) = (i mod cols, i div cols)). The vertex shader projects with the
pinhole intrinsics into the tile's clip space, then maps the tile into the framebuffer's
clip space; four ``gl_ClipDistance`` planes (the tile's frustum sides) clip each instance to
its own tile, so geometry of one hypothesis never bleeds into a neighbour. The fragment
shader writes the camera-frame z (perspective-correct, so exact at the pixel centre) into an
R32F target; a 24-bit depth buffer resolves visibility. The table plane is a second instanced
draw (one quad per tile) in ``table: gpu`` mode; by default (``table: analytic``) the table's
ray-plane depth is composited behind the block in NumPy, which is exact because the block
rests on the table and the camera is above it (and saves a full-tile fill). Batches larger
than the framebuffer (``max_framebuffer`` px a side) are rendered in chunks.

``render_scores`` fuses the per-pixel depth score of Eq. 7 into the same pass (the observed
window is a texture; the score of the nearest fragment wins the depth test; pixels with no
return keep the outlier-only score), so only the per-tile sums travel back to NumPy. The depth
likelihood uses it when ``fused: true``.

Needs an EGL OpenGL >= 3.3 driver (Mesa llvmpipe on CPU; a GPU where present). If none can be
created, construction raises :class:`NotAvailableError`; the fallback is the (slow) reference
renderer ``vtk`` (``likelihood.renderer.kind: vtk``).
"""

from __future__ import annotations

import ctypes
from contextlib import contextmanager
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.errors import NotAvailableError
from bctoolkit.core.registry import register
from bctoolkit.sim.render.base import DepthRendererBase, RendererConfig

__all__ = ["BatchedRenderer"]

_VERT = """
#version 330
in vec3 in_p;
in vec4 in_X0;
in vec4 in_X1;
in vec4 in_X2;
uniform int u_table;
uniform vec4 u_T0;
uniform vec4 u_T1;
uniform vec4 u_T2;
uniform vec4 u_K;       // fx, fy, cx + 0.5, cy + 0.5 of the tile window
uniform vec2 u_size;    // tile width, height [px]
uniform int u_cols;
uniform int u_rows;
uniform vec2 u_nf;      // near, far [m]
out float v_z;
flat out ivec2 v_tile;
out float gl_ClipDistance[4];
void main() {
    vec4 p = vec4(in_p, 1.0);
    vec3 pc = (u_table == 1) ? vec3(dot(u_T0, p), dot(u_T1, p), dot(u_T2, p))
                             : vec3(dot(in_X0, p), dot(in_X1, p), dot(in_X2, p));
    float Z = pc.z;
    float xt = (u_K.x * pc.x + u_K.z * Z) * 2.0 / u_size.x - Z;
    float yt = (u_K.y * pc.y + u_K.w * Z) * 2.0 / u_size.y - Z;
    int i = gl_InstanceID;
    int col = i % u_cols;
    int row = i / u_cols;
    gl_ClipDistance[0] = Z - xt;
    gl_ClipDistance[1] = Z + xt;
    gl_ClipDistance[2] = Z - yt;
    gl_ClipDistance[3] = Z + yt;
    float xb = (xt + Z * (1.0 + 2.0 * float(col))) / float(u_cols) - Z;
    float yb = (yt + Z * (1.0 + 2.0 * float(row))) / float(u_rows) - Z;
    float n = u_nf.x, f = u_nf.y;
    gl_Position = vec4(xb, yb, (f + n) / (f - n) * Z - 2.0 * f * n / (f - n), Z);
    v_z = Z;
    v_tile = ivec2(col * int(u_size.x), row * int(u_size.y));
}
"""

# occluder variant: instance k is drawn into tile in_tile (its place in the plain pass), so
# its rasterisation is bit-identical to the plain pass's
_VERT_OCC = (_VERT.replace("in vec4 in_X2;", "in vec4 in_X2;\nin float in_tile;")
             .replace("int i = gl_InstanceID;", "int i = int(in_tile + 0.5);"))
assert "int(in_tile" in _VERT_OCC

_FRAG_DEPTH = """
#version 330
in float v_z;
flat in ivec2 v_tile;
out float f_depth;
void main() { f_depth = v_z; }
"""

_FRAG_SCORE = """
#version 330
in float v_z;
flat in ivec2 v_tile;
// RG32F: r = observed window depth [m] (0 = missing), g = background score
uniform sampler2D u_ob;
uniform float u_A;         // log((1 - p_out) / (2 b))
uniform float u_inv_b;     // 1 / b
uniform float u_c;         // log(p_out) + c_out
out float f_score;
void main() {
    // one fetch: the costly part
    vec2 ob = texelFetch(u_ob, ivec2(gl_FragCoord.xy) - v_tile, 0).rg;
    float s = u_c;
    if (ob.x > 0.0) {
        float t = u_A - abs(ob.x - v_z) * u_inv_b - u_c;
        s = u_c + max(t, 0.0) + log(1.0 + exp(-abs(t)));
    }
    f_score = s - ob.y;  // relative to the background's score
}
"""

# GL >= 4.3: read the observation with imageLoad (less CPU than texelFetch on llvmpipe, see
# docs/decisions.md, 'Batched renderer: imageLoad')
_FRAG_SCORE_IMAGE = (_FRAG_SCORE.replace("#version 330", "#version 430")
                     .replace("uniform sampler2D u_ob;",
                              "layout(rg32f, binding = 0) readonly uniform image2D u_ob;")
                     .replace("texelFetch(u_ob, ivec2(gl_FragCoord.xy) - v_tile, 0)",
                              "imageLoad(u_ob, ivec2(gl_FragCoord.xy) - v_tile)"))
assert "imageLoad" in _FRAG_SCORE_IMAGE and "sampler2D" not in _FRAG_SCORE_IMAGE

# Fixed occluder (the peg on the tool, the same for every hypothesis): its depth [m] (0 = none)
# is a second texture; a fragment behind it scores 0 relative to the background, i.e. the
# background's score, which the caller computed with the occluder composited in (exact
# per-pixel min: the depth test keeps the nearest fragment, and if that one is behind the
# occluder all are). No ``discard``: it would cost llvmpipe its early depth test.
# Only fragments inside the occluder's pixel bounding box (u_occ_box = u0, v0, u1, v1 of the
# window, half-open) fetch it: the rest of the tile pays one integer compare.
_OCC_MAIN = "void main() {\n"
_OCC_TEST = """    ivec2 q = ivec2(gl_FragCoord.xy) - v_tile;
    if (all(greaterThanEqual(q, u_occ_box.xy)) && all(lessThan(q, u_occ_box.zw))) {
        float occ = FETCH;
        if (occ > 0.0 && occ < v_z) { f_score = 0.0; return; }  // = the background's (peg's) score
    }
"""
_FRAG_SCORE_OCC = (_FRAG_SCORE.replace(
    "uniform sampler2D u_ob;",
    "uniform sampler2D u_ob;\nuniform sampler2D u_occ;\nuniform ivec4 u_occ_box;")
    .replace(_OCC_MAIN, _OCC_MAIN + _OCC_TEST.replace("FETCH", "texelFetch(u_occ, q, 0).r")))
_FRAG_SCORE_IMAGE_OCC = (_FRAG_SCORE_IMAGE.replace(
    "readonly uniform image2D u_ob;",
    "readonly uniform image2D u_ob;\n"
    "layout(r32f, binding = 1) readonly uniform image2D u_occ;\nuniform ivec4 u_occ_box;")
    .replace(_OCC_MAIN, _OCC_MAIN + _OCC_TEST.replace("FETCH", "imageLoad(u_occ, q).r")))
assert "u_occ" in _FRAG_SCORE_OCC and "return;" in _FRAG_SCORE_OCC
assert "u_occ" in _FRAG_SCORE_IMAGE_OCC and "return;" in _FRAG_SCORE_IMAGE_OCC

_GL_CLIP_DISTANCE0 = 0x3000
_EGL = []


def _egl_lost() -> bool:
    """True if no EGL context is current right after entering ours (context lost)."""
    if not _EGL:
        try:
            lib = ctypes.CDLL("libEGL.so.1")
            lib.eglGetCurrentContext.restype = ctypes.c_void_p
            _EGL.append(lib)
        except OSError:
            _EGL.append(None)
    lib = _EGL[0]
    return lib is not None and not lib.eglGetCurrentContext()


@register("renderer", "batched")
class BatchedRenderer(DepthRendererBase):
    """Instanced, tiled depth rendering of many pose hypotheses per draw (moderngl/EGL)."""

    class Config(RendererConfig):
        kind: Literal["batched"] = "batched"
        max_framebuffer: int = Field(4096, ge=64, le=16384,
                                     description="framebuffer side limit, px")
        backend: str = Field("egl", description="moderngl standalone backend")
        cull: bool = Field(True,
                           description="cull back faces (the mesh is closed, outward normals)")
        image_load: bool = Field(True, description="fused scorer reads the observation with "
                                 "imageLoad where GL >= 4.3 (else texelFetch)")

    def __init__(self, cfg, task):
        self.ctx = None  # the GL context; None until built and after close()
        super().__init__(cfg, task)
        self.context_rebuilds = 0
        self.last_occluded = 0
        self._build_gl()

    def _build_gl(self) -> None:
        """Create the EGL context and every GL object (again after a context loss)."""
        try:
            import moderngl

            self.ctx = moderngl.create_standalone_context(backend=self.cfg.backend, require=330)
        except Exception as e:  # no EGL / no GL 3.3 driver
            raise NotAvailableError(
                f"renderer 'batched': could not create an OpenGL 3.3 context on backend "
                f"{self.cfg.backend!r} ({e}). Install Mesa EGL (apt-get install libegl1 libgl1) "
                f"or use the reference renderer (renderer.kind: vtk)."
            ) from e
        self._mgl = moderngl
        ctx = self.ctx
        self.gl_renderer = ctx.info.get("GL_RENDERER", "?")
        for k in range(4):
            ctx.enable_direct(_GL_CLIP_DISTANCE0 + k)
        self.prog_depth = ctx.program(vertex_shader=_VERT, fragment_shader=_FRAG_DEPTH)
        self._image_load = bool(self.cfg.image_load and ctx.version_code >= 430)
        if self._image_load:
            v430 = _VERT.replace("#version 330", "#version 430")
            v430_occ = _VERT_OCC.replace("#version 330", "#version 430")
            self.prog_score = ctx.program(vertex_shader=v430, fragment_shader=_FRAG_SCORE_IMAGE)
            self.prog_score_occ = ctx.program(vertex_shader=v430_occ,
                                              fragment_shader=_FRAG_SCORE_IMAGE_OCC)
        else:
            self.prog_score = ctx.program(vertex_shader=_VERT, fragment_shader=_FRAG_SCORE)
            self.prog_score_occ = ctx.program(vertex_shader=_VERT_OCC,
                                              fragment_shader=_FRAG_SCORE_OCC)
        self._progs = {"depth": self.prog_depth, "score": self.prog_score,
                       "score_occ": self.prog_score_occ}
        mesh = self.geometry.hole_mesh()
        verts = np.asarray(mesh.vertices, dtype=np.float32)
        faces = np.asarray(mesh.faces, dtype=np.int32)
        # the convex hull's vertices: their image box is the block's (projection keeps convexity)
        self._hull_vertices = np.asarray(mesh.convex_hull.vertices, dtype=np.float64)
        self._vbo = ctx.buffer(verts.tobytes())
        self._ibo = ctx.buffer(faces.tobytes())
        self._tbo = ctx.buffer(reserve=4 * 3 * 4)  # table quad, set per camera
        self._tibo = ctx.buffer(np.array([0, 1, 2, 0, 2, 3], dtype=np.int32).tobytes())
        self._inst_cap = 0
        self._inst = None
        self._vaos: dict = {}
        self._fbo = None
        self._fbo_key = None
        self._obs_tex = None
        self._occ_tex = None
        if self.intrinsics is not None:
            self._upload_camera()

    @contextmanager
    def _current(self):
        """Make this renderer's context current (several may coexist in a process). If the
        context was lost, rebuild it: destroying a Drake RenderEngineVtk (EGL) terminates the
        process's shared EGL display, after which the old context silently renders garbage."""
        with self.ctx:
            lost = self.cfg.backend == "egl" and _egl_lost()
        if lost:
            self.context_rebuilds += 1
            self._build_gl()
        with self.ctx:
            yield

    # ------------------------------------------------------------------ GL resources
    def _ensure_instances(self, n: int) -> None:
        if n <= self._inst_cap:
            return
        cap = max(n, 256)
        self._inst = self.ctx.buffer(reserve=cap * 12 * 4, dynamic=True)
        # occluder pass: the reaching hypotheses' X rows and their tiles
        self._inst_occ = self.ctx.buffer(reserve=cap * 12 * 4, dynamic=True)
        self._tile_occ = self.ctx.buffer(reserve=cap * 4, dynamic=True)
        self._inst_cap = cap
        self._vaos = {}
        for name, prog in self._progs.items():
            attrs = [(self._inst, "4f 4f 4f/i", "in_X0", "in_X1", "in_X2")]
            if name == "score_occ":
                attrs = [(self._inst_occ, "4f 4f 4f/i", "in_X0", "in_X1", "in_X2"),
                         (self._tile_occ, "1f/i", "in_tile")]
            meshes = (("block", self._vbo, self._ibo), ("table", self._tbo, self._tibo))
            for what, vbo, ibo in meshes:
                self._vaos[name, what] = self.ctx.vertex_array(
                    prog, [(vbo, "3f", "in_p"), *attrs], index_buffer=ibo, index_element_size=4)

    def _layout(self):
        h, w = self.shape
        m = self.cfg.max_framebuffer
        cols = max(1, m // w)
        rows = max(1, m // h)
        return h, w, cols, rows

    def _ensure_fbo(self, fb_w: int, fb_h: int) -> None:
        """Grow (never shrink) the R32F colour + 24-bit depth framebuffer to fb_w x fb_h."""
        if self._fbo_key is not None and self._fbo_key[0] >= fb_w and self._fbo_key[1] >= fb_h:
            return
        if self._fbo is not None:
            self._fbo.release()
            for a in self._fbo_attach:
                a.release()
        ctx = self.ctx
        W = max(fb_w, self._fbo_key[0] if self._fbo_key else 0)
        H = max(fb_h, self._fbo_key[1] if self._fbo_key else 0)
        color = ctx.renderbuffer((W, H), components=1, dtype="f4")
        depth = ctx.depth_renderbuffer((W, H))
        self._fbo_attach = (color, depth)
        self._fbo = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
        self._fbo_key = (W, H)

    def _on_camera(self) -> None:
        with self._current():
            self._upload_camera()

    def _upload_camera(self) -> None:
        X_CW = np.linalg.inv(self.X_WC)
        self._X_CW = X_CW
        c = self.X_WC[:2, 3]
        s = self.cfg.table_half_size
        quad = np.array([[c[0] - s, c[1] - s, 0], [c[0] + s, c[1] - s, 0],
                         [c[0] + s, c[1] + s, 0], [c[0] - s, c[1] + s, 0]], dtype=np.float32)
        self._tbo.write(quad.tobytes())
        K = self.render_intrinsics
        h, w = self.shape
        for prog in self._progs.values():
            prog["u_K"].value = (K.fx, K.fy, K.cx + 0.5, K.cy + 0.5)
            prog["u_size"].value = (float(w), float(h))
            prog["u_nf"].value = (self.cfg.near, self.cfg.far)
            for r, name in enumerate(("u_T0", "u_T1", "u_T2")):
                prog[name].value = tuple(float(x) for x in X_CW[r])

    # ------------------------------------------------------------------ drawing
    def _draw_chunks(self, poses: np.ndarray, mode: str, clear_value: float,
                     flags: np.ndarray | None = None):
        """Draw the hypotheses chunk by chunk; yield (start, n, framebuffer (rows*h, cols*w)
        float32, rows, cols) per chunk, tile i of the chunk at (row, col) = divmod(i, cols).
        ``flags`` (N,) bool: hypotheses drawn by the occluder shader instead (``score``)."""
        h, w, cols_max, rows_max = self._layout()
        per_chunk = cols_max * rows_max
        X = self.X_CO(poses)[:, :3, :].astype(np.float32)  # rows of X_CO, (N, 3, 4)
        N = len(poses)
        prog = self._progs[mode]
        self._ensure_instances(min(N, per_chunk))
        for start in range(0, N, per_chunk):
            n = min(per_chunk, N - start)
            cols = min(cols_max, n)
            rows = -(-n // cols)
            fb_w, fb_h = cols * w, rows * h
            self._ensure_fbo(fb_w, fb_h)
            Xc = X[start:start + n]
            occ_k = None
            if flags is not None:  # plain pass without the reaching hypotheses (zero: no geometry)
                occ_k = np.flatnonzero(flags[start:start + n])
                Xc = Xc.copy()
                Xc[occ_k] = 0.0
            self._inst.write(np.ascontiguousarray(Xc).tobytes())
            prog["u_cols"].value = cols
            prog["u_rows"].value = rows
            vp = (0, 0, fb_w, fb_h)
            self._begin_pass(vp, clear_value)
            prog["u_table"].value = 0
            self._vaos[mode, "block"].render(self._mgl.TRIANGLES, instances=n)
            if occ_k is not None and len(occ_k):  # the reaching ones, in their own tiles
                self._draw_occluded(X[start + occ_k], occ_k, cols, rows)
            if self.cfg.table == "gpu" and occ_k is None:
                prog["u_table"].value = 1
                self._vaos[mode, "table"].render(self._mgl.TRIANGLES, instances=n)
            raw = self._fbo.read(viewport=vp, components=1, dtype="f4")
            yield start, n, np.frombuffer(raw, dtype=np.float32).reshape(fb_h, fb_w), rows, cols

    def _begin_pass(self, vp: tuple[int, int, int, int], clear_value: float) -> None:
        """Bind and clear the framebuffer's viewport ``vp``; depth test and culling on."""
        ctx = self.ctx
        fbo = self._fbo
        fbo.use()
        fbo.viewport = vp
        fbo.clear(clear_value, 0.0, 0.0, 0.0, depth=1.0, viewport=vp)
        ctx.enable(self._mgl.DEPTH_TEST)
        if self.cfg.cull:
            # the y-down pixel mapping mirrors the image: outward (CCW) faces appear CW
            ctx.front_face = "cw"
            ctx.enable(self._mgl.CULL_FACE)
        else:
            ctx.disable(self._mgl.CULL_FACE)

    def _draw_occluded(self, X_occ: np.ndarray, tiles: np.ndarray, cols: int, rows: int) -> None:
        """Draw hypotheses (rows of X_CO ``X_occ``) by the occluder shader into ``tiles`` of
        the current framebuffer (their tiles in the plain pass: same rasterisation)."""
        po = self.prog_score_occ
        po["u_cols"].value = cols
        po["u_rows"].value = rows
        po["u_table"].value = 0
        self._inst_occ.write(np.ascontiguousarray(X_occ).tobytes())
        self._tile_occ.write(tiles.astype(np.float32).tobytes())
        self._vaos["score_occ", "block"].render(self._mgl.TRIANGLES, instances=len(tiles))
        if self.cfg.table == "gpu":  # every hypothesis is flagged then (see _may_reach)
            po["u_table"].value = 1
            self._vaos["score_occ", "table"].render(self._mgl.TRIANGLES, instances=len(tiles))

    def render(self, poses) -> np.ndarray:
        """(N, 3) planar hole poses -> (N, h, w) float32 camera-frame depth [m], 0 = no return
        (h, w: the ROI window, the full image by default)."""
        poses = self._check(poses)
        h, w = self.shape
        out = np.empty((len(poses), h, w), dtype=np.float32)
        with self._current():
            self._render_into(poses, out)
        if self.cfg.table == "analytic":  # the block rests on the table: it is always in front
            np.copyto(out, self.background()[None], where=out == 0)
        return out

    def _render_into(self, poses, out) -> None:
        h, w = self.shape
        for start, n, fb, rows, cols in self._draw_chunks(poses, "depth", 0.0):
            tiles = fb.reshape(rows, h, cols, w).transpose(0, 2, 1, 3).reshape(rows * cols, h, w)
            out[start:start + n] = tiles[:n]

    def render_scores(self, poses, obs_window: np.ndarray, bg_scores: np.ndarray,
                      A: float, inv_b: float, c: float,
                      occluder: np.ndarray | None = None) -> np.ndarray:
        """Sum over the window's pixels of the Eq. 7 pixel score, fused into the render pass.

        obs_window: (h, w) observed depth of the ROI window [m], 0 where missing; bg_scores:
        (h, w) pixel scores of :meth:`background` (what a pixel shows where no block
        fragment lands). A fragment at depth õ scores c + softplus(A - |o - õ|/b - c) where
        o > 0, else the outlier-only c = log(p_out) + c_out. Each tile sums
        bg_score + [hit] (score - bg_score). Returns (N,) float64 sums.

        occluder: optional (h, w) depth [m] (0 = none) of fixed geometry in front of which
        no block fragment shows (the peg on the tool): block fragments behind it are
        scored as the background, so those pixels keep ``bg_scores``, which must then be the
        scores of the background with the occluder composited in (per-pixel min). ``None``
        (or all zero): the plain shader.
        """
        poses = self._check(poses)
        with self._current():
            return self._render_scores(poses, obs_window, bg_scores, A, inv_b, c, occluder)

    def _render_scores(self, poses, obs_window, bg_scores, A, inv_b, c,
                       occluder=None) -> np.ndarray:
        h, w = self.shape
        obs = np.ascontiguousarray(obs_window, dtype=np.float32)
        bg = np.ascontiguousarray(bg_scores, dtype=np.float32)
        if obs.shape != (h, w) or bg.shape != (h, w):
            raise ValueError(f"render_scores: obs_window and bg_scores must be {(h, w)}, "
                             f"got {obs.shape}, {bg.shape}")
        if self._obs_tex is None or self._obs_tex.size != (w, h):
            if self._obs_tex is not None:
                self._obs_tex.release()
            self._obs_tex = self.ctx.texture((w, h), 2, dtype="f4")
            self._obs_tex.filter = (self._mgl.NEAREST, self._mgl.NEAREST)
        self._obs_tex.write(np.stack([obs, bg], axis=-1).tobytes())
        reach = np.zeros(len(poses), dtype=bool)  # hypotheses drawn with the occluder shader
        if occluder is not None:
            occ = np.ascontiguousarray(occluder, dtype=np.float32)
            if occ.shape != (h, w):
                raise ValueError(f"render_scores: occluder must be {(h, w)}, got {occ.shape}")
            if np.any(occ > 0):
                reach = self._may_reach(poses, occ > 0)
            if reach.any():
                if self._occ_tex is None or self._occ_tex.size != (w, h):
                    if self._occ_tex is not None:
                        self._occ_tex.release()
                    self._occ_tex = self.ctx.texture((w, h), 1, dtype="f4")
                    self._occ_tex.filter = (self._mgl.NEAREST, self._mgl.NEAREST)
                self._occ_tex.write(occ.tobytes())
                rows, cols = np.flatnonzero(occ.any(axis=1)), np.flatnonzero(occ.any(axis=0))
                self.prog_score_occ["u_occ_box"].value = (int(cols[0]), int(rows[0]),
                                                          int(cols[-1]) + 1, int(rows[-1]) + 1)
        #: hypotheses of the last call scored by the occluder shader (tests, benches)
        self.last_occluded = int(reach.sum())
        return self._score_pass(poses, reach, A, inv_b, c) + float(np.sum(bg, dtype=np.float64))

    def _score_pass(self, poses, reach, A, inv_b, c) -> np.ndarray:
        """Per-tile sums of (score - background score) for ``poses``: the plain shader, and
        the hypotheses with ``reach[i]`` by the occluder shader in their own tiles (a second
        draw into the same framebuffer, so the rasterisation is that of the plain pass)."""
        h, w = self.shape
        occ = bool(reach.any())
        progs = (self.prog_score, self.prog_score_occ) if occ else (self.prog_score,)
        if self._image_load:
            self._obs_tex.bind_to_image(0, read=True, write=False)
            if occ:
                self._occ_tex.bind_to_image(1, read=True, write=False)
        else:
            self._obs_tex.use(location=0)
            if occ:
                self._occ_tex.use(location=1)
        for p in progs:
            if not self._image_load:
                p["u_ob"].value = 0
            p["u_A"].value = float(A)
            p["u_inv_b"].value = float(inv_b)
            p["u_c"].value = float(c)
        if occ and not self._image_load:
            self.prog_score_occ["u_occ"].value = 1
        out = np.empty(len(poses), dtype=np.float64)
        flags = reach if occ else None
        for start, n, fb, rows, cols in self._draw_chunks(poses, "score", 0.0, flags):
            # rows of w pixels in float32 (pairwise), then the h rows of each tile in float64
            sums = fb.reshape(rows * h * cols, w).sum(axis=1).reshape(rows, h, cols)
            sums = sums.sum(axis=1, dtype=np.float64).reshape(-1)
            out[start:start + n] = sums[:n]
        return out

    def _may_reach(self, poses: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """(N,) bool: whether hypothesis i's block can put a fragment on an occluder pixel
        (``mask`` (h, w)). Conservative: no separating direction (of 32) between the image of
        the mesh's convex-hull vertices (projection keeps convexity) and the occluder's pixel
        centres. Where one exists, the occluder test never fires and the plain shader gives the
        same sum, so those hypotheses skip the occluder's fetch (and with none, the plain
        shader runs)."""
        N = len(poses)
        if self.cfg.table == "gpu":  # the table quad is drawn in every tile
            return np.ones(N, dtype=bool)
        X = self.X_CO(poses)
        # hull vertices in C, (N, V, 3)
        p = self._hull_vertices[None] @ X[:, :3, :3].transpose(0, 2, 1) + X[:, None, :3, 3]
        Z = p[..., 2]
        behind = np.any(Z <= self.cfg.near, axis=1)
        Z = np.where(Z > self.cfg.near, Z, 1.0)
        K = self.render_intrinsics
        uv = np.stack([K.fx * p[..., 0] / Z + K.cx, K.fy * p[..., 1] / Z + K.cy],
                      axis=-1)  # (N, V, 2)
        # separating-axis test along 32 directions: the block's image lies in the convex hull
        # of its projected hull vertices, so if its extent along d misses the occluder's pixel
        # centres' extent (0.5 px of slack), no block fragment lands on an occluder pixel
        a = np.arange(32) * (np.pi / 32)
        D = np.stack([np.cos(a), np.sin(a)], axis=1)  # (32, 2)
        v, u = np.nonzero(mask)
        q = np.stack([u, v], axis=1).astype(np.float64) @ D.T  # (M, 32)
        b = uv @ D.T  # (N, V, 32)
        apart = (b.max(axis=1) < q.min(axis=0) - 0.5) | (b.min(axis=1) > q.max(axis=0) + 0.5)
        return behind | ~np.any(apart, axis=1)

    def close(self) -> None:
        """Release the GL context (idempotent)."""
        if self.ctx is not None:
            self.ctx.release()
            self.ctx = None
