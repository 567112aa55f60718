import numpy as np
import pytest
from helpers import dot_image

from lipphys.observe import dots


def test_dot_peaks_are_subpixel():
    img = dot_image((60.3, 50.7))
    peaks = dots.dot_peaks(img, 13, 25, 8)
    assert len(peaks) == 1
    np.testing.assert_allclose(peaks[0], [60.3, 50.7], atol=0.15)


def test_dot_on_a_dark_band_is_a_prominent_peak():
    img = np.full((80, 120), 200.0, np.float32)
    img[30:40, :] = 170.0  # a dark band thinner than the top-hat (the lip border)
    yy, xx = np.mgrid[0:80, 0:120]
    img[np.hypot(xx - 60.3, yy - 35.2) < 4] = 60.0  # an ink dot on the band
    peaks = dots.dot_peaks(img, 15, 25, 9)
    assert len(peaks) == 1
    assert np.linalg.norm(peaks[0] - [60.3, 35.2]) < 1.0
    # The band alone is no dot.
    img2 = img.copy()
    img2[np.hypot(xx - 60.3, yy - 35.2) < 4] = 170.0
    assert len(dots.dot_peaks(img2, 15, 25, 9)) == 0


def test_parabola_offset_finds_the_vertex_and_ignores_non_maxima():
    x0 = 0.3
    f = -2.0 * (np.arange(-1, 2) - x0) ** 2 + 5.0
    assert dots.parabola_offset(*f) == pytest.approx(x0)
    assert dots.parabola_offset(1.0, 0.0, 1.0) == 0.0  # a minimum
    assert dots.parabola_offset(1.0, 1.0, 1.0) == 0.0  # flat
    # Vectorized, and the correlation-peak refinement clips to half a pixel.
    out = dots.parabola_offset(np.array([4.0, 1.0]), np.array([5.0, 0.0]), np.array([4.0, 1.0]))
    np.testing.assert_array_equal(out, [0.0, 0.0])
    score = np.zeros((3, 3), np.float32)
    score[1] = [1.0, 1.0, -10.0]
    dx, dy = dots.subpixel_peak(score, (1, 1))
    assert -0.5 <= dx < 0 and dy == 0.0


def test_peak_candidates_find_dots_on_a_dark_band_with_their_area():
    # Two dots on a dark band (short lips): thresholded blobs merge with the band, peaks
    # stand apart, strongest first, each with about its own area.
    img = np.full((60, 120), 200.0, np.float32)
    img[27:33, :] = 120.0
    yy, xx = np.mgrid[0:60, 0:120]
    for u, dark in ((40, 170.0), (80, 150.0)):
        img[np.hypot(xx - u, yy - 30) <= 3.0] -= dark - 40
    cand = dots.peak_candidates(img, 9, 20)
    assert len(cand) >= 2
    inner = cand[(cand[:, 0] > 10) & (cand[:, 0] < 110)]  # the band's ends at the border aside
    np.testing.assert_allclose(inner[:2, :2], [[40, 30], [80, 30]], atol=0.6)
    assert 15 <= inner[0, 2] <= 45  # a 3 px radius dot is ~28 px


def test_a_line_runs_through_an_edge_spot_but_not_through_a_dot():
    """line_through: about 1 on a thin dark line (a lip's rim seen edge-on), low on a dot,
    also on a dot at the end of a line (a mouth corner) and on a dot on a faint band."""
    img = np.full((100, 200), 200.0, np.float32)
    img[20:23, :] = 120.0                       # a thin dark line across the view
    img[60:63, 100:] = 60.0                     # the closed mouth's line, from x = 100 on
    img[80:84, :] = 185.0                       # a faint band
    yy, xx = np.mgrid[0:100, 0:200]
    for cx, cy in ((40.0, 45.0), (96.0, 61.5), (150.0, 82.0)):  # alone, at the line's end,
        img[np.hypot(xx - cx, yy - cy) < 4] = 60.0                # on the faint band
    ink = dots.ink_map(img, 13)
    ring = 13 / dots.TOPHAT_PER_DIAMETER
    on_line = dots.line_through(ink, np.array([[70.0, 21.0], [150.0, 61.0]]), ring)
    assert (on_line > 0.8).all()
    at_dots = dots.line_through(ink, np.array([[40.0, 45.0], [96.0, 61.5], [150.0, 82.0]]),
                                ring)
    assert (at_dots < 0.3).all(), at_dots


def test_frame_dots_leave_out_peaks_on_a_line(config):
    from lipphys.observe.track import frame_dots

    img = np.full((100, 200), 200.0, np.float32)
    yy, xx = np.mgrid[0:100, 0:200]
    # A lip's rim seen edge-on: a thin dark line, darkest (a peak of the top-hat) at x = 100.
    img[20:23, :] = (120.0 - 10.0 * np.cos((xx[20:23] - 100.0) / 15.0))
    img[np.hypot(xx - 40.0, yy - 60.0) < 4] = 60.0
    pred = np.array([[40.0, 60.0], [100.0, 21.0]])
    def near_line(found):  # within reach of the mark predicted on the line
        return found[np.linalg.norm(found - pred[1], axis=1) < 20]

    found, _ = frame_dots(img, pred, 13, 25, 1.0)
    assert len(near_line(found))  # the line's peaks pass as dots ...
    found, _ = frame_dots(img, pred, 13, 25, config["observe"]["track"]["max_line_ratio"])
    assert not len(near_line(found))  # ... unless checked
    assert np.linalg.norm(found - [40.0, 60.0], axis=1).min() < 0.3  # the dot stays


def test_ink_at_reads_the_smoothed_top_hat_at_the_nearest_pixel():
    import cv2

    from lipphys.observe.dots import ink_at

    ink = np.zeros((40, 60), np.float32)
    ink[20, 30] = 100.0
    smooth = cv2.GaussianBlur(ink, (0, 0), 1.0)
    got = ink_at(ink, [[30.2, 19.8], [31.4, 20.0], [-5.0, 100.0]])
    np.testing.assert_allclose(got, [smooth[20, 30], smooth[20, 31], smooth[39, 0]])
    assert got[0] > got[1] > 0


def test_a_knot_on_a_dark_band_stands_out_less_than_a_dot_as_dark():
    """The same top-hat darkness on a dot and on a band of shading running through a point:
    the dot keeps nearly all of it, the band's knot next to none."""
    from lipphys.observe.dots import ink_at, ink_standout

    ink = np.zeros((60, 160), np.float32)
    yy, xx = np.mgrid[:60, :160]
    ink[(xx - 30) ** 2 + (yy - 30) ** 2 <= 16] = 60.0  # a dot 9 px across
    ink[27:34, 60:150] = 60.0  # a band as dark, 7 px wide
    points = np.array([[30.0, 30.0], [100.0, 30.0]])
    dark = ink_at(ink, points)
    assert abs(dark[0] - dark[1]) < 0.1 * dark[0]
    standout = ink_standout(ink, points, 9.0)
    assert standout[0] > 0.8 * dark[0] and standout[1] < 0.1 * dark[1]
    assert ink_standout(ink, np.zeros((0, 2)), 9.0).shape == (0,)


def _inked(centre, light, size=(80, 100), radius=3.5, ink=0.35):
    """A view of skin of albedo 1 with an ink disc of albedo ``ink``, under the light
    ``light(xx, yy)`` (the light multiplies both), blurred as the footage is."""
    import cv2

    yy, xx = np.mgrid[0:size[0], 0:size[1]].astype(float)
    inside = np.zeros(size)
    for dy in np.linspace(-0.375, 0.375, 4):  # anti-aliased by supersampling
        for dx in np.linspace(-0.375, 0.375, 4):
            inside += np.hypot(xx + dx - centre[0], yy + dy - centre[1]) < radius
    albedo = 1.0 - (1.0 - ink) * inside / 16
    return cv2.GaussianBlur((light(xx, yy) * albedo).astype(np.float32), (0, 0), 0.7)


def test_the_ratio_top_hat_weighs_a_dot_in_shade_as_one_in_light():
    """The light multiplies skin and ink alike: the same dot under three times the light is
    three times as dark in grey levels (``ink_map``) and as dark as a ratio
    (``ink_ratio_map``); light alone is no feature."""
    centre = (50.3, 40.6)
    peak = {}
    for light in (50.0, 150.0):
        img = _inked(centre, lambda xx, yy, light=light: np.full_like(xx, light))
        peak[light] = [m(img, 9)[40, 50] for m in (dots.ink_map, dots.ink_ratio_map)]
    assert peak[150.0][0] / peak[50.0][0] == pytest.approx(3.0, rel=0.05)
    floor = dots.RATIO_FLOOR_GREY  # the ratio is of grey levels above it
    for light in (50.0, 150.0):
        assert peak[light][1] == pytest.approx(
            np.log((light + floor) / (0.35 * light + floor)), rel=0.1)  # less the blur
    assert peak[150.0][1] / peak[50.0][1] < 1.25
    ramp = _inked(centre, lambda xx, yy: 60.0 + 0.5 * xx, ink=1.0)
    assert np.abs(dots.ink_ratio_map(ramp, 9)[10:-10, 10:-10]).max() < 1e-3


def test_centre_dots_are_not_pulled_by_a_dark_band_or_shadow_beside_the_dot():
    """A dot half a pixel from a dark band (the mouth line beside an upper-lip mark) or a
    shadow's edge (under the lower lip): the wide mean shift that reaches the dot from a
    label a pixel or two off is pulled towards the band or away from the shadow; the narrow
    one on the ratio top-hat (``centre_dots``) centres it."""
    centre = np.array([50.4, 40.3])
    below = centre[1] + 3.5 + 0.5  # the dot's rim, and half a pixel
    worlds = {"band": lambda xx, yy: np.where(np.abs(yy - below - 1) < 1.0, 40.0, 110.0),
              "shadow": lambda xx, yy: np.where(yy > below, 50.0, 110.0)}
    for name, light in worlds.items():
        img = _inked(centre, light)
        ink, ratio = dots.ink_map(img, 11), dots.ink_ratio_map(img, 7)
        # (From a label on the band's side the reach runs past the centre, and the narrow
        # shift stops nearer the band, as off as the wide one: not tested.)
        for offset in ([1.0, -1.0], [-1.5, 0.0], [0.0, 0.0]):
            start = centre[None] + [offset]
            wide = dots.refine_centres(ink, start, 0.6 * 7)[0]
            got = dots.centre_dots(ink, ratio, start, 7.0)[0]
            assert abs(wide[1] - centre[1]) > 0.15, (name, wide - centre)
            assert np.linalg.norm(got - centre) < 0.12, (name, got - centre)


def test_a_mean_shift_stops_at_its_tolerance_or_its_steps():
    img = _inked((50.3, 40.6), lambda xx, yy: np.full_like(xx, 100.0))
    ink = dots.ink_map(img, 11)
    start = np.array([[52.5, 41.5]])
    converged = dots.refine_centres(ink, start, 4.2, 50, 1e-6)
    np.testing.assert_allclose(converged[0], (50.3, 40.6), atol=0.05)
    one = dots.refine_centres(ink, start, 4.2, iterations=1)
    assert 0.2 < np.linalg.norm(one - start) < np.linalg.norm(converged - start)
    assert np.linalg.norm(dots.refine_centres(ink, start, 4.2, 50, 0.5) - converged) > 1e-3
