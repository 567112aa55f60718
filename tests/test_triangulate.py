import cv2
import numpy as np
from helpers import cam_dict, two_cameras

from lipphys.observe import triangulate


def test_rays_that_meet_give_the_point_with_zero_gap(rng):
    c1, c2 = two_cameras()
    X = rng.normal(scale=20, size=(30, 3))
    uv = np.stack([c1.project(X)[0], c2.project(X)[0]], axis=1)[None]  # (1, 30, 2, 2)
    out = triangulate.triangulate_tracks(uv, {"direct": cam_dict(c1),
                                              "mirror_flipped": cam_dict(c2)})
    np.testing.assert_allclose(out["xyz"][0], X, atol=1e-7)
    assert np.nanmax(out["gap"]) < 1e-7
    assert not out["flags"].any()


def test_agrees_with_opencv_on_noisy_projections(rng):
    c1, c2 = two_cameras()
    X = rng.normal(scale=20, size=(50, 3))
    u1 = c1.project(X)[0] + rng.normal(scale=0.3, size=(50, 2))
    u2 = c2.project(X)[0] + rng.normal(scale=0.3, size=(50, 2))
    out = triangulate.triangulate_tracks(np.stack([u1, u2], 1)[None],
                                         {"direct": cam_dict(c1), "mirror_flipped": cam_dict(c2)})
    P1 = c1.K @ np.column_stack([c1.R, c1.t])
    P2 = c2.K @ np.column_stack([c2.R, c2.t])
    h = cv2.triangulatePoints(P1, P2, u1.T, u2.T)
    ref = (h[:3] / h[3]).T
    # Midpoint and DLT differ at the noise level only.
    assert np.abs(out["xyz"][0] - ref).max() < 0.2
    assert np.abs(out["xyz"][0] - X).max() < 1.0
    assert (out["gap"][0] > 0).all()


def test_parallel_and_lost_rays_flagged():
    c = np.zeros(3)
    d = np.array([[0, 0, 1.0]])
    xyz, gap, parallel = triangulate.closest_point(c, d, np.array([10.0, 0, 0]), d)
    assert parallel[0] and np.isnan(xyz).all()
    c1, c2 = two_cameras()
    uv = np.full((1, 1, 2, 2), np.nan)
    uv[0, 0, 0] = [600, 300]
    out = triangulate.triangulate_tracks(uv, {"direct": cam_dict(c1),
                                              "mirror_flipped": cam_dict(c2)})
    assert np.isnan(out["xyz"]).all() and out["flags"][0, 0] == triangulate.LOST_IN_VIEW
