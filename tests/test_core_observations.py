import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from bctoolkit.core.actions import PoseBounds, ProbeAction
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.observations import (
    CameraIntrinsics,
    ContactObservation,
    ContactPrediction,
    DepthObservation,
    StopReason,
)

K = CameraIntrinsics.from_fov(8, 6, 0.8)


def test_depth_rejects_nan_and_points_to_from_raw():
    d = np.full((6, 8), 0.3)
    d[1, 2] = np.nan
    with pytest.raises(ObservationError, match=r"DepthObservation\.depth.*from_raw"):
        DepthObservation(d, K, np.eye(4))
    obs = DepthObservation.from_raw(d, K, np.eye(4))
    assert not obs.valid[1, 2] and obs.depth[1, 2] == 0.0 and obs.valid.sum() == 47


@given(
    hnp.arrays(
        np.float64, (6, 8), elements=st.floats(allow_nan=True, allow_infinity=True, width=64)
    )
)
def test_from_raw_accepts_any_float_image(d):
    """Any float image gives missing returns for NaN/inf/<= 0 and out-of-range pixels, or,
    when most returns lie outside the camera's working range (a wrong unit), a typed error."""
    hit = np.isfinite(d) & (d > 0)
    inside = hit & (d >= K.near) & (d <= K.far)
    if 2 * np.count_nonzero(hit & ~inside) > np.count_nonzero(hit):
        with pytest.raises(ObservationError, match="working range"):
            DepthObservation.from_raw(d, K, np.eye(4))
        return
    obs = DepthObservation.from_raw(d, K, np.eye(4))
    assert np.all(np.isfinite(obs.depth)) and np.all(obs.depth >= 0)
    assert np.array_equal(obs.valid, inside)


def test_depth_shape_dtype_and_pose_errors():
    with pytest.raises(ObservationError, match=r"expected shape \(6, 8\)"):
        DepthObservation(np.zeros((8, 6)), K, np.eye(4))
    with pytest.raises(ObservationError, match="numeric"):
        DepthObservation(np.full((6, 8), "a"), K, np.eye(4))
    with pytest.raises(ObservationError, match="X_WC"):
        DepthObservation(np.zeros((6, 8)), K, np.eye(4) * 2)
    with pytest.raises(ObservationError, match="negative"):
        DepthObservation(-np.ones((6, 8)), K, np.eye(4))


def _contact(n=5, **kw):
    args = dict(
        t=np.linspace(0, 1, n),
        wrench_S=np.tile([0.0, 0.0, -5.0, 0.0, 0.0, 0.0], (n, 1)),
        X_WT=np.tile(np.eye(4), (n, 1, 1)),
        stop_reason="force_threshold",
        action=ProbeAction(0.0, 0.0, 0.0),
    )
    args.update(kw)
    return ContactObservation(**args)


def test_contact_observation_validates():
    c = _contact()
    assert c.stop_reason is StopReason.FORCE_THRESHOLD and c.in_contact
    w = np.zeros((5, 6))
    w[2, 1] = np.inf
    with pytest.raises(ObservationError, match=r"wrench_S.*NaN/inf"):
        _contact(wrench_S=w)
    with pytest.raises(ObservationError, match=r"wrench_S: expected shape \(5, 6\)"):
        _contact(wrench_S=np.zeros((5, 3)))
    with pytest.raises(ObservationError, match="stop_reason"):
        _contact(stop_reason="bored")
    with pytest.raises(ObservationError, match="non-decreasing"):
        _contact(t=np.array([0, 2, 1, 3, 4.0]))


def test_probe_action_and_bounds():
    with pytest.raises(ObservationError, match="dx"):
        ProbeAction(np.nan, 0.0)
    with pytest.raises(ObservationError, match="dtheta"):
        ProbeAction(0.0, 0.0, "1")
    a = ProbeAction(0.01, 0.0, 3 * np.pi)
    assert a.dtheta == pytest.approx(np.pi)
    np.testing.assert_allclose(
        a.tool_pose([0.5, 0.0, np.pi / 2]), [0.5, 0.01, -np.pi / 2], atol=1e-12
    )
    b = PoseBounds.around([0.5, 0, 0], 0.01)
    assert b.full_yaw
    s = b.sample(1000, np.random.default_rng(0))
    assert b.contains(s).all()
    assert np.all(np.isfinite(b.log_density(s)))
    assert b.log_density([[0.6, 0, 0]])[0] == -np.inf
    with pytest.raises(ObservationError, match="hi > lo"):
        PoseBounds([0, 0, 0], [1, -1, 1])


def test_contact_prediction_invalid_rows_are_sanitised():
    pts = np.zeros((2, 3, 3))
    pts[1, 0] = np.nan
    p = ContactPrediction([True, True], [0.1, 0.2], pts, np.ones((2, 3), bool), [True, True])
    assert (
        p.valid.tolist() == [True, False] and not p.mask[1].any() and np.isfinite(p.points_W).all()
    )
    assert len(p.take([0])) == 1


def test_intrinsics_scaled_keeps_fov():
    K2 = K.scaled(16, 12)
    assert K2.fov_y == pytest.approx(K.fov_y)
    with pytest.raises(ObservationError, match="width"):
        CameraIntrinsics(0, 4, 1, 1, 0, 0)


def test_descent_schedule_slows_down_around_the_landing_heights():
    from bctoolkit.core.config import ScenarioConfig
    from bctoolkit.core.task import TaskModel

    sc = ScenarioConfig(
        geometry={"kind": "rectangle", "chamfer": 0.001, "pocket_depth": 0.015},
        probe={
            "approach_height": 0.01,
            "max_displacement": 0.03,
            "speed": 0.02,
            "contact_speed": 0.005,
            "contact_band": 0.002,
            "contact_band_below": 0.002,
        },
    )
    task = TaskModel.from_config(sc)
    pieces = task.descent_schedule(0.032)
    # fast to 2 mm above the top, slow to 2 mm below the chamfer (1 mm), fast, slow around the
    # pocket floor (25 mm below the start), fast to the end; contiguous, covering [0, travel]
    expect = [
        (0.0, 0.008, 0.02),
        (0.008, 0.013, 0.005),
        (0.013, 0.023, 0.02),
        (0.023, 0.027, 0.005),
        (0.027, 0.032, 0.02),
    ]
    np.testing.assert_allclose(np.array(pieces), np.array(expect), atol=1e-12)
    # the default: 0.5 mm below each landing height
    dflt = TaskModel.from_config(ScenarioConfig(geometry={"kind": "rectangle"}))
    assert dflt.descent_schedule(0.022) == [
        (0.0, 0.008, 0.02),
        (0.008, 0.0105, 0.005),
        (0.0105, 0.022, 0.02),
    ]
    off = TaskModel.from_config(
        sc.model_copy(update={"probe": sc.probe.model_copy(update={"contact_speed": None})})
    )
    assert off.descent_schedule(0.032) == [(0.0, 0.032, 0.02)]


def test_descent_schedule_free_speed_keeps_the_slow_bands_and_the_brakes():
    """A faster free-space speed changes only the free pieces: the slow bands stay, the last
    ``brake_distance`` before a band and the first ``brake_after`` after one run at ``speed``."""
    from bctoolkit.core.config import ScenarioConfig
    from bctoolkit.core.task import TaskModel

    sc = ScenarioConfig(
        geometry={"kind": "rectangle", "chamfer": 0.001, "pocket_depth": 0.015},
        probe={"approach_height": 0.01, "max_displacement": 0.03, "speed": 0.02,
               "contact_speed": 0.005, "contact_band": 0.002, "contact_band_below": 0.002},
    )
    task = TaskModel.from_config(sc)
    old = task.descent_schedule(0.032)
    assert task.descent_schedule(0.032, None, 0.004, 0.003) == old  # free_speed = speed
    pieces = task.descent_schedule(0.032, 0.05, 0.003, 0.004)
    expect = [
        (0.0, 0.005, 0.05), (0.005, 0.008, 0.02),  # brake before the top band
        (0.008, 0.013, 0.005),
        (0.013, 0.017, 0.02), (0.017, 0.020, 0.05), (0.020, 0.023, 0.02),  # after, fast, before
        (0.023, 0.027, 0.005),
        (0.027, 0.031, 0.02), (0.031, 0.032, 0.05),  # after the floor band, then fast
    ]
    np.testing.assert_allclose(np.array(pieces), np.array(expect), atol=1e-12)
    # brakes longer than a free piece: the whole piece at speed
    long = task.descent_schedule(0.032, 0.05, 0.01, 0.01)
    assert [v for _, _, v in long] == [0.02, 0.005, 0.02, 0.005, 0.02]
    np.testing.assert_allclose([p[:2] for p in long], [p[:2] for p in old], atol=1e-12)
    # contiguous cover of [0, travel] in every case
    for p in (pieces, long):
        np.testing.assert_allclose([a for a, _, _ in p[1:]], [b for _, b, _ in p[:-1]])
        assert p[0][0] == 0.0 and p[-1][1] == 0.032
    off = TaskModel.from_config(
        sc.model_copy(update={"probe": sc.probe.model_copy(update={"contact_speed": None})}))
    assert off.descent_schedule(0.032, 0.05, 0.003, 0.003) == [(0.0, 0.032, 0.05)]
