import numpy as np
import pytest

from lipphys.core.geometry import Camera
from lipphys.evaluate.calib_spread import calibration_spread, triangulation_jacobian
from lipphys.observe import calib
from lipphys.observe.triangulate import triangulate_tracks


@pytest.fixture(scope="module")
def rig():
    """A rig calibrated from noisy corners of a known camera and mirror, and tracks of
    marks near the face seen through it."""
    from test_calib import _known_rig_views

    rng = np.random.default_rng(4)
    _, _, _, obj, _, direct, seen = _known_rig_views(rng, n_images=12)
    noisy = [[(p + rng.normal(0.0, 0.05, p.shape)).astype(np.float32) for p in view]
             for view in (direct, seen)]
    cameras = calib.calibrate_rig(*noisy, obj, (1280, 720))
    X = np.array([0.0, 0.0, 450.0]) + rng.uniform(-25, 25, (6, 17, 3))  # (T, P, 3) mm
    uv = np.stack([Camera.from_dict(cameras[v]).project(X.reshape(-1, 3))[0].reshape(6, 17, 2)
                   for v in ("direct", "mirror_flipped")], axis=2)
    return cameras, uv


def _moved(cameras, uv, delta):
    rig = cameras["rig"]
    moved = calib.rig_cameras(np.asarray(rig["params"]) + delta, rig["n_dist"],
                              cameras["image_size"])
    return triangulate_tracks(uv, moved, 0.0)["xyz"].reshape(-1, 3)


def test_the_points_derivatives_predict_a_recalibrated_triangulation(rig):
    """A draw of the rig's error moves the triangulated points as their derivatives say:
    the linear prediction is the exact re-triangulation to a hundredth of the move."""
    cameras, uv = rig
    keep = np.ones(uv.shape[:2], bool)
    jac = triangulation_jacobian(uv, cameras, keep)
    base = _moved(cameras, uv, 0.0)
    cov = np.asarray(cameras["rig"]["covariance"])
    rng = np.random.default_rng(9)
    for delta in rng.multivariate_normal(np.zeros(len(cov)), cov, size=3):
        exact = _moved(cameras, uv, delta) - base
        assert np.abs(exact).max() > 1e-3  # the draw does move the points
        np.testing.assert_allclose(jac @ delta, exact, atol=0.01 * np.abs(exact).max())


def test_the_expected_error_is_the_mean_of_the_draws_and_places_an_observation(rig):
    """The expected RMS error, in closed form (the trace), is the root of the mean squared
    RMS over the draws; an observed error far beyond the draws falls at the top."""
    cameras, uv = rig
    keep = np.ones(uv.shape[:2], bool)
    out = calibration_spread(uv, cameras, keep, np.random.default_rng(1), observed_rms=50.0,
                             thresholds=(0.0, 50.0))
    jac = triangulation_jacobian(uv, cameras, keep)
    cov = np.asarray(cameras["rig"]["covariance"])
    draws = np.random.default_rng(2).multivariate_normal(np.zeros(len(cov)), cov, size=4000)
    # The RMS of the points' 3D error lengths, as the diagnostics measure it.
    mc = np.sqrt(np.mean((np.einsum("nkr,dr->dnk", jac, draws) ** 2).sum(-1)))
    assert out["expected_rms_mm"] == pytest.approx(mc, rel=0.05)
    q = out["rms_quantiles_mm"]
    assert 0 < q["0.05"] < q["0.5"] < out["expected_rms_mm"] * 1.5 and q["0.5"] < q["0.95"]
    assert out["observed_quantile"] == 1.0
    assert out["share_over_mm"] == {"0": 1.0, "50": 0.0}
