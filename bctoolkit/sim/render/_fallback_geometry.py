"""A minimal stand-in geometry (box block with a box pocket, in frame O) with the parts of the
geometry API the renderers use: ``hole_mesh()``, ``hole_obj(path)``, ``block_height``,
``pocket_depth``, ``symmetry``, ``block_footprint`` bounds.

Used by the render/depth tests and the benchmark so that they do not depend on a particular
geometry plugin; the renderers themselves only call the geometry API.
"""

from __future__ import annotations

import numpy as np


class BoxPocketGeometry:
    """Box block (footprint ``block_size`` centred at ``block_offset`` in O's xy, z in
    [-block_height, 0]) minus a box pocket (``pocket_size``, centred on O's z-axis, depth
    ``pocket_depth``), plus an optional notch (``notch``: (cx, cy, sx, sy) in O's xy [m]) that
    breaks the pocket's symmetry. ``symmetry`` lists the yaw angles mapping the solid onto
    itself: {0, π} for a centred block and pocket without notch, {0} otherwise."""

    def __init__(self, block_size=(0.06, 0.05), block_height=0.03, pocket_size=(0.024, 0.012),
                 pocket_depth=0.02, block_offset=(0.0, 0.0), notch=(0.012, 0.004, 0.008, 0.008)):
        self.name = "box_pocket"
        self.block_size = tuple(float(s) for s in block_size)
        self.block_height = float(block_height)
        self.pocket_size = tuple(float(s) for s in pocket_size)
        self.pocket_depth = float(pocket_depth)
        self.block_offset = tuple(float(s) for s in block_offset)
        self.notch = None if notch is None else tuple(float(s) for s in notch)
        symmetric = self.notch is None and np.allclose(self.block_offset, 0.0)
        self.symmetry = np.array([0.0, np.pi]) if symmetric else np.array([0.0])
        self._mesh = None

    @property
    def footprint_radius(self) -> float:
        """Radius [m] of a disc about O's origin containing the block footprint."""
        hx, hy = 0.5 * self.block_size[0], 0.5 * self.block_size[1]
        ox, oy = self.block_offset
        return float(np.hypot(abs(ox) + hx, abs(oy) + hy))

    def hole_mesh(self):
        if self._mesh is None:
            import trimesh

            bx, by = self.block_size
            H, d = self.block_height, self.pocket_depth
            block = trimesh.creation.box((bx, by, H))
            block.apply_translation([self.block_offset[0], self.block_offset[1], -0.5 * H])
            eps = 1e-3  # cutters poke through the top face
            px, py = self.pocket_size
            cut = trimesh.creation.box((px, py, d + eps))
            cut.apply_translation([0.0, 0.0, -0.5 * (d + eps) + eps])
            cutters = [cut]
            if self.notch is not None:
                cx, cy, sx, sy = self.notch
                n = trimesh.creation.box((sx, sy, d + eps))
                n.apply_translation([cx, cy, -0.5 * (d + eps) + eps])
                cutters.append(n)
            pocket = trimesh.boolean.union(cutters) if len(cutters) > 1 else cutters[0]
            mesh = trimesh.boolean.difference([block, pocket])
            mesh.merge_vertices()
            mesh.fix_normals()
            self._mesh = mesh
        return self._mesh.copy()

    def hole_obj(self, path) -> str:
        mesh = self.hole_mesh()
        # flat faces: un-merge so each face has its own (face) normals as vertex normals
        flat = mesh.copy()
        flat.unmerge_vertices()
        text = flat.export(file_type="obj", include_normals=True)
        with open(path, "w") as f:
            f.write(text)
        return str(path)
