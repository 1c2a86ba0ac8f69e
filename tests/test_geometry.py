import pickle

import numpy as np
import pytest
import shapely
import trimesh
from shapely import affinity

from bctoolkit.core import registry
from bctoolkit.core.config import build, load_yaml
from bctoolkit.core.errors import ConfigError, GeometryError
from bctoolkit.geometry.convex import pieces_contain
from bctoolkit.geometry.meshes import mesh_distance

FIVE = ["rectangle", "ellipse", "rectangle_teeth", "ellipse_teeth", "arch"]
SQUARE = [[-0.01, -0.01], [0.01, -0.01], [0.01, 0.01], [-0.01, 0.01]]


@pytest.fixture(scope="module")
def geoms():
    return {k: build("geometry", {"kind": k}) for k in FIVE}


def test_registry_lists_the_five_and_polygon():
    assert set(FIVE + ["polygon"]) <= set(registry.names("geometry"))


@pytest.mark.parametrize("kind", FIVE)
def test_defaults_sizes_frames_and_meshes(geoms, kind):
    g = geoms[kind]
    assert g.name == kind
    x0, y0, x1, y1 = g.peg_profile.bounds
    assert 0.02 <= max(x1 - x0, y1 - y0) <= 0.036
    assert abs(g.peg_profile.centroid.x) < 3e-3 and abs(g.peg_profile.centroid.y) < 3e-3
    # pocket = profile grown by the clearance: every peg boundary point is ≥ clearance inside
    assert g.pocket_profile.buffer(-g.clearance + 1e-9).contains(g.peg_profile)
    assert g.pocket_profile.area > g.peg_profile.area
    H, d, L = g.block_height, g.pocket_depth, g.peg_length
    hole, peg = g.hole_mesh(), g.peg_mesh()
    for m in (hole, peg):
        assert m.is_watertight and m.is_winding_consistent and m.volume > 0
        vn = np.asarray(m.vertex_normals)
        np.testing.assert_allclose(np.linalg.norm(vn, axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(hole.bounds, [[-0.04, -0.04, -H], [0.04, 0.04, 0.0]], atol=1e-12)
    np.testing.assert_allclose(hole.volume, 0.08 * 0.08 * H - g.pocket_profile.area * d, rtol=1e-9)
    assert peg.bounds[0, 2] == 0.0 and peg.bounds[1, 2] == pytest.approx(L)
    np.testing.assert_allclose(peg.volume, g.peg_profile.area * L, rtol=1e-9)
    # outward normals: a small step along the face normal leaves the solid
    c = hole.triangles_center
    n = hole.face_normals
    assert np.all(g.signed_distance(c + 1e-5 * n) > 0)
    assert np.all(g.signed_distance(c - 1e-5 * n) < 0)


@pytest.mark.parametrize("kind", FIVE)
def test_obj_export_has_normals_and_round_trips(geoms, kind, tmp_path):
    g = geoms[kind]
    path = tmp_path / f"{kind}.obj"
    text = g.hole_obj(path)
    assert path.read_text() == text
    assert text.count("\nvn ") == len(g.hole_mesh().vertices)
    assert "//" in text.splitlines()[-1]
    m = trimesh.load(path, force="mesh")
    assert m.is_watertight
    np.testing.assert_allclose(m.volume, g.hole_mesh().volume, rtol=1e-6)
    m = trimesh.load_mesh(trimesh.util.wrap_as_stream(g.peg_obj()), file_type="obj")
    np.testing.assert_allclose(m.volume, g.peg_mesh().volume, rtol=1e-6)
    v, f, vn = g.hole_arrays()
    assert v.shape == vn.shape and f.dtype == np.int64 and f.max() < len(v)


@pytest.mark.parametrize("kind", FIVE)
@pytest.mark.parametrize("chamfer", [0.0, 0.0008])
def test_convex_decomposition_is_exact(kind, chamfer):
    g = build("geometry", {"kind": kind, "chamfer": chamfer})
    pieces = g.convex_pieces()
    assert len(pieces) >= 2
    vol = 0.0
    for v in pieces:
        hull = trimesh.convex.convex_hull(v)
        assert hull.volume > 0
        vol += hull.volume
        # convex: every listed vertex is a hull vertex or lies on the hull
        assert np.all(np.abs(trimesh.proximity.signed_distance(hull, v)) < 1e-9)
    solid = g.hole_mesh().volume
    np.testing.assert_allclose(vol, solid, rtol=1e-9)  # union volume == solid volume
    # point membership: random points (dense near the pocket) are in exactly one piece iff in
    # the solid; with the equal volumes this bounds the overlap to measure zero
    rng = np.random.default_rng(7)
    pts = np.concatenate([rng.uniform([-0.042, -0.042, -0.042], [0.042, 0.042, 0.002], (6000, 3)),
                          rng.uniform([-0.02, -0.02, -0.027], [0.02, 0.02, 0.001], (6000, 3))])
    count = pieces_contain(pieces, pts).sum(axis=1)
    inside = g.contains_O(pts)
    assert np.array_equal(count > 0, inside)
    assert count.max() == 1
    # and the signed distance agrees on the side
    assert np.array_equal(g.signed_distance(pts) < 0, inside)
    if chamfer:  # the chamfer band really removes material
        assert solid < build("geometry", {"kind": kind}).hole_mesh().volume
    text = g.convex_piece_obj(0)
    assert text.count("\nvn ") > 0


@pytest.mark.parametrize("kind", FIVE)
def test_symmetry_maps_profile_onto_itself(geoms, kind):
    g = geoms[kind]
    want = {"rectangle": 2, "ellipse": 2, "rectangle_teeth": 1, "ellipse_teeth": 1, "arch": 1}[kind]
    assert len(g.symmetry) == want and g.symmetry[0] == 0.0
    assert np.all((g.symmetry >= 0) & (g.symmetry < 2 * np.pi))
    for poly in (g.peg_profile, g.pocket_profile):
        for s in g.symmetry:
            rot = affinity.rotate(poly, s, origin=(0, 0), use_radians=True)
            assert shapely.symmetric_difference(rot, poly).area < 1e-9 * poly.area
        # and the next-larger candidate does not
        for s in (np.pi / 2, np.pi) if want == 1 else (np.pi / 2,):
            rot = affinity.rotate(poly, s, origin=(0, 0), use_radians=True)
            assert shapely.symmetric_difference(rot, poly).area > 1e-3 * poly.area


def test_teeth_break_symmetry_and_declared_order():
    assert build("geometry", {"kind": "rectangle_teeth", "teeth": []}).symmetry_order == 2
    four = [(0.015, 0), (0, 0.015), (-0.015, 0), (0, -0.015)]
    g = build("geometry", {"kind": "ellipse_teeth", "diameters": (0.03, 0.03), "teeth": four})
    assert g.symmetry_order == 4
    assert build("geometry", {"kind": "polygon", "outline": SQUARE}).symmetry_order == 4
    # a rectangular (not square) block limits the group to C2
    g = build("geometry", {"kind": "polygon", "outline": SQUARE, "block_footprint": (0.08, 0.06)})
    assert g.symmetry_order == 2
    assert build("geometry", {"kind": "rectangle", "symmetry_order": 1}).symmetry_order == 1
    with pytest.raises(GeometryError, match="symmetry_order"):
        build("geometry", {"kind": "rectangle", "symmetry_order": 4})


def test_signed_distance_known_values(geoms):
    g = geoms["rectangle"]  # 30 x 20 mm peg, pocket 31 x 21 mm, 25 mm deep, block 80x80x40
    p = np.array([
        [0.0, 0.0, -0.030],  # under the pocket floor: 5 mm to the floor
        [0.0, 0.0, -0.010],  # in the pocket: 10.5 mm to the long walls
        [0.0, 0.0, 0.010],  # above the pocket: to the rim edge
        [0.05, 0.0, -0.02],  # beside the block: 10 mm
        [0.0, 0.03, -0.001],  # in the top wall region, 1 mm below the top
        [0.0, 0.0, -0.025],  # on the pocket floor
    ])
    want = [-0.005, 0.0105, np.hypot(0.0105, 0.01), 0.01, -0.001, 0.0]
    np.testing.assert_allclose(g.signed_distance(p), want, atol=1e-12)


@pytest.mark.parametrize("kind", FIVE)
def test_signed_distance_matches_mesh_distance(geoms, kind):
    g = geoms[kind]
    rng = np.random.default_rng(8)
    pts = np.concatenate([rng.uniform([-0.05, -0.05, -0.05], [0.05, 0.05, 0.01], (800, 3)),
                          rng.uniform([-0.02, -0.02, -0.03], [0.02, 0.02, 0.005], (800, 3))])
    sd = g.signed_distance(pts)
    # brute force over the mesh triangles (trimesh's closest_point is not exact)
    dist = mesh_distance(g.hole_mesh().triangles, pts)
    np.testing.assert_allclose(np.abs(sd), dist, atol=1e-12)
    assert np.array_equal(sd < 0, g.contains_O(pts))
    # and with a chamfer (patch-wise minimum): against brute force, and on the boundary
    gc = build("geometry", {"kind": kind, "chamfer": 0.0008})
    near_rim = rng.uniform([-0.022, -0.022, -0.004], [0.022, 0.022, 0.003], (600, 3))
    pts = np.concatenate([pts, near_rim])
    sdc = gc.signed_distance(pts)
    np.testing.assert_allclose(np.abs(sdc), mesh_distance(gc.hole_mesh().triangles, pts),
                               atol=1e-12)
    assert np.array_equal(sdc < 0, gc.contains_O(pts))
    pc, nc = gc.sample_hole_surface(300, rng)
    assert np.all(np.abs(gc.signed_distance(pc)) < 1e-12)
    sdc = gc.signed_distance(pc + 1e-4 * nc)  # 0.1 mm off the surface along the normal
    assert np.all((sdc > 0) & (sdc <= 1e-4 + 1e-12)) and np.median(sdc) == pytest.approx(1e-4)


def test_peg_fits_the_pocket_with_the_clearance(geoms):
    for kind, g in geoms.items():
        pts, _ = g.sample_peg_surface(3000, np.random.default_rng(9))
        pts_O = pts + [0.0, 0.0, -g.pocket_depth + 0.002]  # peg inserted, tip 2 mm above floor
        sd = g.signed_distance(pts_O)
        assert sd.min() >= g.clearance - 1e-9, kind
        assert sd[pts_O[:, 2] < -0.005].min() < g.clearance * 1.5  # walls are that close


@pytest.mark.parametrize("kind", FIVE)
def test_surface_sampling_deterministic_and_on_surface(geoms, kind):
    g = geoms[kind]
    a, na = g.sample_hole_surface(500, np.random.default_rng(10))
    b, nb = g.sample_hole_surface(500, np.random.default_rng(10))
    assert np.array_equal(a, b) and np.array_equal(na, nb)
    assert not np.array_equal(a, g.sample_hole_surface(500, np.random.default_rng(11))[0])
    assert np.all(np.abs(g.signed_distance(a)) < 1e-9)
    np.testing.assert_allclose(np.linalg.norm(na, axis=1), 1.0)
    assert np.mean(g.signed_distance(a + 1e-5 * na) > 0) > 0.99
    p, n = g.sample_peg_surface(500, np.random.default_rng(12))
    assert p.shape == n.shape == (500, 3)
    assert np.all((p[:, 2] >= -1e-12) & (p[:, 2] <= g.peg_length + 1e-12))
    side = (p[:, 2] > 1e-6) & (p[:, 2] < g.peg_length - 1e-6)
    assert np.all(np.abs(n[side, 2]) < 1e-12)  # side normals are horizontal
    prof = g.peg_profile
    assert np.all(shapely.distance(prof.exterior, shapely.points(p[side, :2])) < 1e-9)
    mp = g.model_points(100, np.random.default_rng(13))
    assert mp.shape == (100, 3)
    with pytest.raises(GeometryError, match="rng"):
        g.sample_hole_surface(5, 0)


def test_polygon_from_yaml_and_python(tmp_path):
    cfg = tmp_path / "geom.yaml"
    cfg.write_text("kind: polygon\nlabel: my_tri\noutline: [[0, 0], [0.03, 0], [0, 0.025]]\n")
    g = build("geometry", load_yaml(cfg))
    assert g.name == "my_tri"
    assert abs(g.peg_profile.centroid.x) < 1e-12 and abs(g.peg_profile.centroid.y) < 1e-12
    assert g.peg_profile.area == pytest.approx(0.5 * 0.03 * 0.025)
    assert g.hole_mesh().is_watertight and g.symmetry_order == 1
    vol = sum(trimesh.convex.convex_hull(v).volume for v in g.convex_pieces())
    np.testing.assert_allclose(vol, g.hole_mesh().volume, rtol=1e-9)
    # an L-shaped (non-convex) outline, not recentered
    L = [[0, 0], [0.02, 0], [0.02, 0.008], [0.008, 0.008], [0.008, 0.02], [0, 0.02]]
    g = build("geometry", {"kind": "polygon", "outline": L, "recenter": False})
    assert g.peg_profile.bounds == pytest.approx((0, 0, 0.02, 0.02))
    assert g.hole_mesh().is_watertight
    vol = sum(trimesh.convex.convex_hull(v).volume for v in g.convex_pieces())
    np.testing.assert_allclose(vol, g.hole_mesh().volume, rtol=1e-9)


@pytest.mark.parametrize("outline, match", [
    ([[0, 0], [0.02, 0.02], [0.02, 0], [0, 0.01]], "not a simple polygon"),  # bow-tie
    ([[0, 0], [0.01, 0], [0.02, 0]], "degenerate"),  # collinear
    ([[0, 0], [0.01, 0]], "at least 3"),
    ([[0, 0], [20, 0], [0, 20]], "millimetres"),
    ([[0, 0], [np.nan, 0], [0, 0.01]], "NaN"),
])
def test_bad_polygons_raise(outline, match):
    # a NaN vertex is refused by the config's finite-number check (ConfigError) before the
    # geometry sees it (issue 17: every numeric config field refuses NaN/inf)
    with pytest.raises((GeometryError, ConfigError), match=match):
        build("geometry", {"kind": "polygon", "outline": outline})


def test_bad_block_parameters_raise():
    with pytest.raises(GeometryError, match="clearance"):
        build("geometry", {"kind": "rectangle", "clearance": 0.025})  # pocket wider than block
    with pytest.raises(GeometryError, match="block_footprint"):
        build("geometry", {"kind": "ellipse", "block_footprint": (0.03, 0.08)})
    with pytest.raises(GeometryError, match="pocket_depth"):
        build("geometry", {"kind": "arch", "pocket_depth": 0.05})
    with pytest.raises(GeometryError, match="chamfer"):
        build("geometry", {"kind": "arch", "chamfer": 0.03})
    with pytest.raises(GeometryError, match="chamfer"):  # collapses the notch edges
        build("geometry", {"kind": "rectangle_teeth", "tooth_height": -0.002, "tooth_width": 0.0015,
                           "chamfer": 0.001})
    with pytest.raises(ConfigError, match="colour: unknown key"):
        build("geometry", {"kind": "rectangle", "colour": "red"})


def test_user_mesh_file(tmp_path):
    box = trimesh.creation.box((0.08, 0.08, 0.04))
    box.apply_translation([0, 0, -0.02])
    for ext in ("obj", "stl"):
        path = tmp_path / f"hole.{ext}"
        box.export(path)
        g = build("geometry", {"kind": "polygon", "outline": SQUARE, "hole_mesh_file": str(path)})
        assert g.hole_mesh().volume == pytest.approx(box.volume)
        assert "vn" in g.hole_obj()
        # the profile still defines contact geometry
        assert g.signed_distance([[0, 0, -0.01]])[0] > 0
    broken = box.copy()
    broken.update_faces(np.arange(len(broken.faces)) != 0)
    broken.export(tmp_path / "open.stl")
    g = build("geometry", {"kind": "polygon", "outline": SQUARE,
                           "hole_mesh_file": str(tmp_path / "open.stl")})
    with pytest.raises(GeometryError, match="not watertight"):
        g.hole_mesh()
    g = build("geometry", {"kind": "rectangle", "hole_mesh_file": str(tmp_path / "missing.obj")})
    with pytest.raises(GeometryError, match="does not exist"):
        g.hole_mesh()


def test_round_pocket_corners_are_the_exact_offset():
    tri = [[0, 0], [0.03, 0], [0, 0.012]]  # acute tip of ~22°
    gm = build("geometry", {"kind": "polygon", "outline": tri})
    gr = build("geometry", {"kind": "polygon", "outline": tri, "pocket_corners": "round"})
    c = gr.clearance
    for g in (gm, gr):
        assert g.pocket_profile.contains(g.peg_profile)
        gap = shapely.distance(g.pocket_profile.exterior, g.peg_profile.exterior)
        assert gap == pytest.approx(c, abs=1e-12)
        assert g.hole_mesh().is_watertight
        vol = sum(trimesh.convex.convex_hull(v).volume for v in g.convex_pieces())
        np.testing.assert_allclose(vol, g.hole_mesh().volume, rtol=1e-9)
    # round: every pocket point is within the clearance of the peg; mitre overshoots the tip
    gap_max = gr.pocket_profile.hausdorff_distance(gr.peg_profile)
    assert c < gap_max <= c / np.cos(np.pi / 16) + 1e-12
    # the rectangle keeps its symmetry with rounded pocket corners
    g = build("geometry", {"kind": "rectangle", "pocket_corners": "round"})
    assert g.symmetry_order == 2 and g.hole_mesh().is_watertight
    assert gm.pocket_profile.hausdorff_distance(gm.peg_profile) > 3 * c


def test_summary_is_plain_data(geoms):
    import json

    d = geoms["arch"].summary()
    assert json.loads(json.dumps(d)) == d
    assert d["kind"] == "arch" and d["symmetry_order"] == 1 and d["convex_pieces"] >= 2
    assert d["peg_size"] == pytest.approx([0.026, 0.025])


def test_pickle_round_trip(geoms):
    g = geoms["ellipse_teeth"]
    g.hole_mesh(), g.convex_pieces()
    h = pickle.loads(pickle.dumps(g))
    assert np.array_equal(h.symmetry, g.symmetry)
    np.testing.assert_allclose(h.hole_mesh().volume, g.hole_mesh().volume)


@pytest.mark.parametrize("kind", FIVE)
def test_peg_convex_pieces(geoms, kind):
    g = geoms[kind]
    pieces = g.peg_convex_pieces()
    vol = sum(trimesh.convex.convex_hull(v).volume for v in pieces)
    np.testing.assert_allclose(vol, g.peg_mesh().volume, rtol=1e-9)
    if kind in ("rectangle", "ellipse", "arch"):
        assert len(pieces) == 1


@pytest.mark.parametrize("kind", ["rectangle", "ellipse", "arch"])
def test_wall_pieces_are_fat(geoms, kind):
    # spokes: one piece behind every pocket edge, no sliver fans (thickness 3V/A ≥ 1 mm)
    for v in geoms[kind].convex_pieces():
        h = trimesh.convex.convex_hull(v)
        assert 3 * h.volume / h.area > 1e-3


@pytest.mark.parametrize("seed", range(6))
def test_random_star_polygons_are_valid_pairs(seed):
    rng = np.random.default_rng(100 + seed)
    k = int(rng.integers(5, 14))
    phi = np.sort(rng.uniform(0, 2 * np.pi, k))
    phi = phi[np.r_[True, np.diff(phi) > 0.15]]
    if len(phi) < 3:
        phi = np.array([0.0, 2.0, 4.0])
    r = rng.uniform(0.006, 0.016, len(phi))
    outline = np.c_[r * np.cos(phi), r * np.sin(phi)]
    try:
        g = build("geometry", {"kind": "polygon", "outline": outline.tolist(), "chamfer": 0.0005})
    except GeometryError as e:  # a narrow concave corner may not take the chamfer: say so
        assert "chamfer" in str(e)
        g = build("geometry", {"kind": "polygon", "outline": outline.tolist()})
    m = g.hole_mesh()
    assert m.is_watertight and m.volume > 0
    pieces = g.convex_pieces()
    vol = sum(trimesh.convex.convex_hull(v).volume for v in pieces)
    np.testing.assert_allclose(vol, m.volume, rtol=1e-9)
    pts = rng.uniform([-0.02, -0.02, -0.03], [0.02, 0.02, 0.002], (3000, 3))
    count = pieces_contain(pieces, pts).sum(axis=1)
    assert np.array_equal(count > 0, g.contains_O(pts)) and count.max() <= 1


def test_example_figure_script_runs(tmp_path):
    import runpy
    from pathlib import Path

    mod = runpy.run_path(str(Path(__file__).parents[1] / "examples" / "geometries.py"))
    out = mod["main"](tmp_path / "g.png")
    assert out.is_file() and out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
