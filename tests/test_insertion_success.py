"""Issue 17, 'Insertion counted as success beside the hole': success is geometric (the peg's
bottom face inside the pocket, at depth, in the TRUE hole frame), a hole pose outside the prior
bounds is a ConfigError, and a hole or prior out of the arm's reach is a WorkspaceError.

The criterion tests use constructed tip poses (no Drake); the world tests build the Drake
world (about 1 s each, so they run in the default suite), one of them the end-to-end insertion
beside the hole.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bctoolkit.core.config import EpisodeConfig, ScenarioConfig, build, load_config, validate
from bctoolkit.core.errors import ConfigError, WorkspaceError
from bctoolkit.core.pose import to_se3
from bctoolkit.metrics.insertion import insertion_outcome

ROOT = Path(__file__).resolve().parents[1]
FRACTION, TOL = 0.6, 0.0005  # InsertConfig defaults: depth_fraction, pocket_tolerance [m]
KINDS = ["rectangle_teeth", "rectangle", "ellipse", "ellipse_teeth", "arch"]


def geometry(kind="rectangle_teeth"):
    return build("geometry", {"kind": kind})


def tip(x, y, yaw, depth):
    """X_OT (4, 4): the peg tip at planar pose (x, y, yaw) in O, ``depth`` [m] below the top."""
    return to_se3(np.array([x, y, yaw]), -depth)


# ----------------------------------------------------------------------------- criterion
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("xy", [(0.1, 0.0), (0.0, -0.06), (0.03, 0.0), (-0.02, 0.02)])
def test_peg_at_depth_beside_the_pocket_is_not_a_success(kind, xy):
    """The old criterion (tip depth below the TRUE top face only) called all of these a
    success: 100 and 60 mm away is beside the block, 30 mm away half on the top face."""
    g = geometry(kind)
    for depth in (FRACTION * g.pocket_depth, 0.9 * g.pocket_depth):
        assert insertion_outcome(g, tip(*xy, 0.0, depth), FRACTION, TOL) == "outside_pocket"


@pytest.mark.parametrize("kind", KINDS)
def test_peg_in_the_pocket_at_depth_is_a_success(kind):
    g = geometry(kind)
    c = g.clearance
    for x, y, yaw in [(0.0, 0.0, 0.0), (0.5 * c, 0.0, 0.0), (0.0, -0.5 * c, 0.0),
                      *[(0.0, 0.0, float(s)) for s in g.symmetry]]:
        for depth in (FRACTION * g.pocket_depth, g.pocket_depth):
            assert insertion_outcome(g, tip(x, y, yaw, depth), FRACTION, TOL) == "success"


@pytest.mark.parametrize("kind", KINDS)
def test_peg_through_the_wall_by_more_than_the_tolerance_is_outside(kind):
    g = geometry(kind)
    grown = g.pocket_profile.buffer(TOL, join_style="mitre")
    poke = grown.bounds[2] - g.peg_profile.bounds[2] + 1e-4  # extreme +x point 0.1 mm beyond
    depth = FRACTION * g.pocket_depth
    assert insertion_outcome(g, tip(poke, 0.0, 0.0, depth), FRACTION, TOL) == "outside_pocket"
    assert insertion_outcome(g, tip(poke, 0.0, 0.0, depth), FRACTION, TOL + 2e-4) == "success"


def test_wrong_yaw_shallow_and_below_floor():
    g = geometry("arch")  # C1: only yaw 0 fits
    d = FRACTION * g.pocket_depth
    assert insertion_outcome(g, tip(0, 0, np.pi, d), FRACTION, TOL) == "outside_pocket"
    assert insertion_outcome(g, tip(0, 0, 0, 0.99 * d), FRACTION, TOL) == "shallow"
    assert insertion_outcome(g, tip(0, 0, 0, g.pocket_depth + 2 * TOL), FRACTION,
                             TOL) == "below_floor"


# ----------------------------------------------------------------------------- config
@pytest.mark.parametrize("hole", [[0.65, 0, 0], [5, 0, 0], [1e9, 0, 0], [0.55, 0.0151, 0.0],
                                  [0.5349, 0.0, 0.0]])
def test_hole_pose_outside_the_prior_bounds_is_a_config_error(hole):
    for cfg in ({"scenario": {"hole_pose": hole}},):
        with pytest.raises(ConfigError) as e:
            validate(EpisodeConfig, cfg)
        msg = str(e.value)
        assert "scenario.hole_pose" in msg and "scenario.bounds" in msg and "null" in msg
    with pytest.raises(ConfigError, match="outside scenario.bounds"):
        load_config(EpisodeConfig, ROOT / "configs" / "episode.yaml",
                    [f"scenario.hole_pose={hole}"])


def test_hole_yaw_outside_restricted_bounds_is_a_config_error_and_wraps():
    bounds = {"center": [0.55, 0.0, 3.0], "half_xy": 0.015, "half_theta": 0.2}
    ok = validate(ScenarioConfig, {"hole_pose": [0.56, -0.01, -3.1], "bounds": bounds})
    assert ok.hole_pose == [0.56, -0.01, -3.1]  # 3.0 + 0.183 rad, wrapped
    with pytest.raises(ConfigError, match="half_theta"):
        validate(ScenarioConfig, {"hole_pose": [0.56, -0.01, 2.7], "bounds": bounds})


def test_in_bounds_and_sampled_hole_poses_stay_valid():
    for hole in ([0.553, -0.004, 0.7], [0.565, -0.015, -3.1], None):
        assert validate(EpisodeConfig, {"scenario": {"hole_pose": hole}}).scenario.hole_pose \
            == hole
    moved = {"hole_pose": [0.65, 0.0, 0.0], "bounds": {"center": [0.65, 0.0, 0.0]}}
    assert validate(ScenarioConfig, moved).hole_pose == [0.65, 0.0, 0.0]


def test_cli_hole_pose_beside_the_bounds_fails_without_traceback(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "bctoolkit.cli", "run",
                        str(ROOT / "configs" / "episode.yaml"), "--set",
                        "scenario.hole_pose=[0.65,0,0]", "--out", str(tmp_path / "ep")],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode != 0
    assert "Traceback" not in r.stderr and "outside scenario.bounds" in r.stderr
    assert not (tmp_path / "ep" / "summary.json").exists()


# ----------------------------------------------------------------------------- world
def _adapter(hole, center=None, **world):
    sc = validate(ScenarioConfig, {"hole_pose": hole, "bounds": {"center": center or hole},
                                   "world": {"kind": "drake_iiwa", **world}})
    from bctoolkit.core.task import TaskModel

    task = TaskModel.from_config(sc)
    return build("adapter", sc.world, sc, task, np.random.default_rng(0))


@pytest.mark.parametrize("hole", [[5.0, 0.0, 0.0], [1e9, 0.0, 0.0], [0.5, 0.79, 0.0]])
def test_hole_off_the_table_is_a_workspace_error(hole):
    pytest.importorskip("pydrake")
    with pytest.raises(WorkspaceError, match="not on the table"):
        _adapter(hole)


def test_hole_and_bounds_out_of_reach_are_workspace_errors():
    pytest.importorskip("pydrake")
    with pytest.raises(WorkspaceError, match="scenario.hole_pose: the arm cannot insert"):
        _adapter([0.95, 0.0, 0.0])
    with pytest.raises(WorkspaceError, match="scenario.bounds: the arm cannot insert"):
        sc_bounds = {"center": [0.7, 0.0, 0.0], "half_xy": 0.15}
        sc = validate(ScenarioConfig, {"hole_pose": [0.6, 0.0, 0.0], "bounds": sc_bounds,
                                       "world": {"kind": "drake_iiwa"}})
        from bctoolkit.core.task import TaskModel

        build("adapter", sc.world, sc, TaskModel.from_config(sc), np.random.default_rng(0))


def test_world_insertion_beside_the_hole_is_not_a_success():
    """The issue's case: the TRUE hole at x = 0.65 m, the peg inserted 100 mm beside it (where
    the old prior centre put the estimate): it reaches the depth in free air beside the block."""
    pytest.importorskip("pydrake")
    hole = [0.65, 0.0, 0.0]
    ad = _adapter(hole)
    try:
        depth = ad.cfg.insert.depth_fraction * ad.task.geometry.pocket_depth
        beside = ad.insert(np.array([0.55, 0.0, 0.0]))
        assert beside.final_depth >= depth  # what the old criterion called a success
        assert not beside.success and beside.reason == "outside_pocket", beside
        inside = ad.insert(np.array(hole))
        assert inside.success and inside.reason == "success", inside
    finally:
        ad.close()
