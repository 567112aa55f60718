"""Where each mark's ink is seen (lipphys.evaluate.ink): the visible centre of its dot."""

import numpy as np
import pytest

from lipphys.core.geometry import Camera
from lipphys.evaluate import ink


def disc_coverage(shape, centre, radius, keep=None, samples=8):
    """Share of each pixel (centres at integer coordinates) inside a disc, by
    ``samples`` x ``samples`` sub-pixel samples; ``keep(u, v)`` masks the disc (an
    occluder)."""
    H, W = shape
    offs = (np.arange(samples) + 0.5) / samples - 0.5
    v, u = np.mgrid[0:H, 0:W].astype(float)
    cover = np.zeros(shape)
    for dv in offs:
        for du in offs:
            uu, vv = u + du, v + dv
            inside = (uu - centre[0]) ** 2 + (vv - centre[1]) ** 2 <= radius ** 2
            if keep is not None:
                inside &= keep(uu, vv)
            cover += inside
    return cover / samples ** 2


def test_a_whole_disc_is_seen_at_its_centre():
    centre = np.array([20.3, 15.7])
    cover = disc_coverage((40, 50), centre, 4.0)
    got = ink.visible_centres(cover, centre[None], 7.0)
    assert np.linalg.norm(got[0] - centre) < 0.01


def test_a_half_hidden_disc_is_seen_at_its_visible_half_s_centroid():
    # Only the half left of the centre shows: its centroid lies 4 r / (3 pi) to the left.
    centre, r = np.array([25.0, 20.0]), 5.0
    cover = disc_coverage((40, 50), centre, r, keep=lambda u, v: u <= centre[0])
    got = ink.visible_centres(cover, centre[None], r + 3)[0]
    assert got[0] == pytest.approx(centre[0] - 4 * r / (3 * np.pi), abs=0.02)
    assert got[1] == pytest.approx(centre[1], abs=0.01)


def test_a_neighbour_s_ink_is_its_own():
    # Two dots 9 px apart, each looked for within 8 px: the nearer point takes each pixel.
    a, b = np.array([20.0, 20.0]), np.array([29.0, 20.5])
    cover = np.maximum(disc_coverage((40, 50), a, 3.0), disc_coverage((40, 50), b, 3.0))
    got = ink.visible_centres(cover, np.stack([a, b]), 8.0)
    assert np.linalg.norm(got[0] - a) < 0.01 and np.linalg.norm(got[1] - b) < 0.01
    # Without the other point the part of its ink within reach pulls the centroid over.
    alone = ink.visible_centres(cover, a[None], 8.0)[0]
    assert alone[0] > a[0] + 1


def test_a_dot_not_seen_or_not_projected_is_nan():
    cover = disc_coverage((40, 50), (20.0, 20.0), 0.8)  # about two pixels' worth
    points = np.array([[20.0, 20.0], [np.nan, np.nan], [60.0, 10.0]])
    got = ink.visible_centres(cover, points, 4.0)
    assert np.isnan(got).all()
    assert np.isfinite(ink.visible_centres(cover, points[:1], 4.0, min_coverage=1.0)).all()


def test_dot_radius_is_half_the_diameter_over_the_depth_times_the_focal_length():
    K = np.array([[800.0, 0, 640], [0, 800.0, 360], [0, 0, 1]])
    near = Camera(K=K, R=np.eye(3), t=np.zeros(3), size=(1280, 720))
    far = Camera(K=K, R=np.eye(3), t=np.array([0.0, 0.0, 100.0]), size=(1280, 720))
    pts = np.array([[[0.0, 0.0, 400.0], [10.0, 5.0, 200.0]]])
    r = ink.dot_radii_px(pts, (near, far), 2.0)
    assert r.shape == (1, 2, 2)
    np.testing.assert_allclose(r[0, :, 0], [800 / 400, 800 / 200])
    np.testing.assert_allclose(r[0, :, 1], [800 / 500, 800 / 300])


def test_the_frame_step_must_be_positive():
    np.testing.assert_array_equal(ink.ink_centre_frames(25, 10), [0, 10, 20])
    with pytest.raises(ValueError, match="step"):
        ink.ink_centre_frames(150, 0)


def test_ink_errors_split_the_tracking_error_at_the_ink_seen(monkeypatch):
    from lipphys.observe.status import GOOD, LOST

    T = 4
    true = np.zeros((T, 17, 2, 2))
    true[..., 0] = np.arange(17)[None, :, None] * 20.0
    monkeypatch.setattr(ink, "true_track_pixels", lambda truth, scene: true)
    centres = true[[0, 2]] + np.array([0.3, 0.0])  # the ink seen 0.3 px right
    uv = true + np.array([0.3, 0.4])  # the tracker 0.4 px below the ink
    status = np.full((T, 17, 2), GOOD[0])
    status[2, 5, 0] = LOST
    occluded = np.zeros((T, 17, 2), bool)
    occluded[0, 3, 1] = True
    out = ink.ink_errors(centres, [0, 2], {"uv": uv, "status": status},
                         {"occluded": occluded}, None)
    for view in ("direct", "mirror"):
        assert out[view]["ink_offset_rms_px"] == pytest.approx(0.3)
        assert out[view]["vs_ink_rms_px"] == pytest.approx(0.4)
        assert out[view]["rms_px"] == pytest.approx(0.5)
        assert out[view]["frames"] == 2
    assert out["direct"]["point_frames"] == 2 * 17 - 1  # the lost mark left out
    assert out["mirror"]["point_frames"] == 2 * 17 - 1  # the hidden mark left out


def test_ink_centres_of_another_run_are_refused(monkeypatch):
    true = np.zeros((5, 17, 2, 2))
    monkeypatch.setattr(ink, "true_track_pixels", lambda truth, scene: true)
    tracks = {"uv": true, "status": np.zeros((5, 17, 2), int)}
    truth = {"occluded": np.zeros((5, 17, 2), bool)}
    with pytest.raises(ValueError, match="frames up to 10, the tracks have 5"):
        ink.ink_errors(np.zeros((2, 17, 2, 2)), [0, 10], tracks, truth, None)
    with pytest.raises(ValueError, match=r"shape \(3, 17, 2, 2\), expected \(2, 17"):
        ink.ink_errors(np.zeros((3, 17, 2, 2)), [0, 2], tracks, truth, None)


def test_flat_dots_are_seen_where_their_marks_project(config, lip, setup):
    """The model's subject carries flat discs in the tangent plane facing both views: the
    visible centre of each, from the renderer's coverage, lies on its mark's projection."""
    from lipphys.evaluate.truth import true_track_pixels
    from lipphys.synth.render import ink_coverage

    truth, cam, mirror = setup
    assert config["speaker"]["subject"] == "model"
    from lipphys.core.geometry import flipped_virtual_camera

    scene = {"camera": cam.to_dict(),
             "virtual_camera_flipped": flipped_virtual_camera(cam, mirror).to_dict()}
    # The first frame, and the first in which the teeth or the tongue hide a mark.
    frames = [0, int(np.flatnonzero(truth["mouth_occluded"][:, :16, 0].any(axis=1))[0])]
    covers = list(ink_coverage(truth, cam, mirror, config["render"], lip.markers, 1, frames))
    for cover in covers:
        assert cover.min() >= 0.0 and cover.max() <= 1.0 and cover.max() > 0.9
    centres = ink.seen_ink_centres(covers, truth, scene, frames,
                                   config["render"]["dot_diameter_mm"],
                                   config["observe"]["split_column"])
    true = true_track_pixels(truth, scene)[frames]
    seen = ~truth["occluded"][frames]
    assert np.isfinite(centres[seen]).all()
    off = np.linalg.norm(centres - true, axis=-1)[seen]
    assert off.max() < 0.35, f"a flat dot seen {off.max():.2f} px off its mark"
    # Hidden by the teeth or the tongue: not seen.
    hidden = truth["occluded"][frames]
    assert hidden.any() and np.isnan(centres[hidden]).all()
