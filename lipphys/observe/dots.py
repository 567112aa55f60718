"""Ink dots in a view image: the black top-hat that makes them stand out, blobs and prominent
peaks of it, mean-shift centres, and sub-pixel peak refinement."""

from __future__ import annotations

import cv2
import numpy as np

#: Top-hat disc of the per-frame dot check, in dot diameters: room for the whole dot, small
#: enough to keep it apart from the mouth corner it touches.
TOPHAT_PER_DIAMETER = 1.6
#: Top-hat disc (px) before a view's dot size is known: generous for dots of a few pixels.
FIRST_TOPHAT_PX = 15
#: Samples on the ring around a peak (its prominence, a line through it).
RING_SAMPLES = 16
#: Radius of the mean shift that brings a first-frame label onto its dot, in dot diameters
#: (``centre_dots``), and its steps: enough to move a label from a blob's edge onto the dot;
#: run to convergence it creeps on towards a dark line or shadow within reach.
REACH_RADIUS_PER_DIAMETER = 0.6
REACH_STEPS = 3
#: Radius of the mean shift that then centres it, in dot diameters: the dot's own core, so
#: that a dark line or shadow beside it (the mouth line, the lower lip's shadow) barely
#: enters the window.
CENTRE_RADIUS_PER_DIAMETER = 0.5
#: Top-hat disc of that centring, in dot diameters (``ink_ratio_map``): just the dot; a wider
#: disc lets the dark surroundings within reach count as ink.
CENTRE_TOPHAT_PER_DIAMETER = 1.0
#: The centring stops once a step moves less than this (px).
CENTRE_TOL_PX = 0.01
#: Grey level added before the logarithm of ``ink_ratio_map``: a few levels of sensor noise,
#: so that the black of the open mouth does not blow the noise up.
RATIO_FLOOR_GREY = 8.0


def ink_map(img, size_px=FIRST_TOPHAT_PX):
    """Black top-hat of a view image: how much darker than its surroundings each pixel is,
    for features smaller than a ``size_px`` disc (ink dots), (H, W) float32."""
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size_px, size_px))
    return cv2.morphologyEx(cv2.GaussianBlur(img, (0, 0), 0.7), cv2.MORPH_BLACKHAT, disc)


def disc_px(per_diameter, diameter_px):
    """An odd disc size (px) of ``per_diameter`` dot diameters, for a top-hat."""
    return int(round(per_diameter * diameter_px)) | 1


def ink_ratio_map(img, size_px):
    """Black top-hat of the logarithm of a view image: by what ratio each pixel is darker
    than its surroundings, for features smaller than a ``size_px`` disc, (H, W) float32
    (nepers). Ink multiplies the skin's albedo and the light multiplies both, so a dot is as
    dark as a ratio in the lip's shade as in its light, where its darkness in grey levels
    (``ink_map``) scales with the light. For centring dots (``centre_dots``), not for
    finding them: the detection thresholds are grey levels.

    Parameters
    ----------
    img : (H, W) float32 ndarray
    size_px : int
    """
    log_img = np.log(np.maximum(img, 0.0).astype(np.float32) + np.float32(RATIO_FLOOR_GREY))
    return ink_map(log_img, size_px)


def ink_at(ink, points):
    """How dark the ink is at each point: the top-hat (``ink_map``), smoothed as its peaks
    are found (``ink_peaks``), at the nearest pixel, (K,) ndarray.

    Parameters
    ----------
    ink : (H, W) float32 ndarray
    points : (K, 2) ndarray
    """
    points = np.asarray(points, float).reshape(-1, 2)
    H, W = ink.shape
    iu = np.clip(np.rint(points[:, 0]).astype(int), 0, W - 1)
    iv = np.clip(np.rint(points[:, 1]).astype(int), 0, H - 1)
    return cv2.GaussianBlur(ink, (0, 0), 1.0)[iv, iu]


def ink_standout(ink, points, ring_px, line_ratio=None):
    """How far each point's ink stands out from every dark line through it: its darkness
    (``ink_at``) times one less the line ratio (``line_through``), (K,) ndarray, >= 0. An ink
    dot keeps nearly all its darkness; a knot on a band of shading as dark (the rim of a
    lip, the mouth line) keeps little, however dark it is.

    Parameters
    ----------
    ink : (H, W) float32 ndarray
    points : (K, 2) ndarray
    ring_px : float
        As ``line_through``: about a dot's diameter.
    line_ratio : (K,) ndarray, optional
        ``line_through(ink, points, ring_px)`` where the caller has it already.
    """
    points = np.asarray(points, float).reshape(-1, 2)
    if not len(points):
        return np.zeros(0)
    if line_ratio is None:
        line_ratio = line_through(ink, points, ring_px)
    return ink_at(ink, points) * np.clip(1.0 - line_ratio, 0.0, 1.0)


def find_dots(img, n_dots=None, min_area=6, max_area=400, contrast=25.0,
              size_px=FIRST_TOPHAT_PX,
              max_aspect=3.5, return_area=False):
    """Dark round blobs (ink dots) in a view image.

    Candidates are connected regions of the black top-hat (dark features smaller than a
    ``size_px`` disc: dots, but not the mouth opening, the lips' outline or shading) above
    ``contrast`` grey levels, roughly round and compact; with ``n_dots`` the strongest
    (largest integrated darkness) are kept.

    Parameters
    ----------
    img : (H, W) float32 ndarray
    n_dots : int, optional

    Returns
    -------
    (K, 2) ndarray
        Dot centres; with ``return_area`` (K, 3), the third column the area in px.
    """
    ink = ink_map(img, size_px)
    mask = (ink > contrast).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    found = []
    for k in range(1, n):
        x, y, w, h, area = stats[k]
        if not min_area <= area <= max_area:
            continue
        if max(w, h) > max_aspect * min(w, h) or area < 0.4 * w * h:  # streaks, edges, rings
            continue
        sl = np.s_[y:y + h, x:x + w]
        wgt = ink[sl] * (labels[sl] == k)
        yy, xx = np.mgrid[y:y + h, x:x + w]
        found.append(((wgt * xx).sum() / wgt.sum(), (wgt * yy).sum() / wgt.sum(), wgt.sum(),
                      area))
    found = np.array(found).reshape(-1, 4)
    if n_dots is not None:
        found = found[np.argsort(-found[:, 2])[:n_dots]]
    # A dot that touches another dark feature (the mouth corner) drags its region's centroid:
    # move each to the peak of the blurred top-hat nearby, where the dot itself is darkest.
    peak_map = cv2.GaussianBlur(ink, (0, 0), 1.5)
    centres = np.array([_local_peak(peak_map, p, 4) for p in found[:, :2]]).reshape(-1, 2)
    return np.column_stack([centres, found[:, 3]]) if return_area else centres


def refine_centres(ink, points, radius, iterations=6, tol_px=0.0):
    """Move each point to the ink-weighted centroid of the disc of ``radius`` around it,
    repeatedly (a mean shift): the centre of a dot, less pulled by dark surroundings than the
    centroid of a thresholded region.

    Parameters
    ----------
    ink : (H, W) ndarray
        Top-hat image (``ink_map``).
    points : (P, 2) ndarray
    radius : float
    iterations : int
        At most this many steps.
    tol_px : float
        A point stops once its step is shorter than this.

    Returns
    -------
    (P, 2) ndarray
    """
    out = np.array(points, dtype=float)
    R = int(np.ceil(radius)) + 2
    H, W = ink.shape
    for k, p in enumerate(out):
        for _ in range(iterations):
            u0, v0 = int(p[0]), int(p[1])
            ys, xs = slice(max(v0 - R, 0), min(v0 + R + 1, H)), slice(max(u0 - R, 0),
                                                                     min(u0 + R + 1, W))
            yy, xx = np.mgrid[ys, xs]
            w = np.clip(ink[ys, xs], 0, None) * (np.hypot(xx - p[0], yy - p[1]) <= radius)
            if w.sum() <= 0:
                break
            step = np.array([(w * xx).sum() / w.sum(), (w * yy).sum() / w.sum()]) - p
            p = p + step
            if np.hypot(*step) < tol_px:
                break
        out[k] = p
    return out


def centre_dots(ink, ratio, points, diameter_px):
    """Centre first-frame labels on their dots: a wide mean shift on the top-hat
    (``ink_map``) brings each onto its dot, a narrow one on the ratio top-hat
    (``ink_ratio_map``, a disc of ``CENTRE_TOPHAT_PER_DIAMETER``) centres it there. The
    wide one alone is pulled towards dark surroundings within its reach (the mouth line
    beside a dot on real-sized lips, the shadow under the lower lip); the narrow one alone
    can stop on a dot's rim.

    Parameters
    ----------
    ink : (H, W) ndarray
        ``ink_map`` of the view, with a disc of about 1.6 diameters.
    ratio : (H, W) ndarray
        ``ink_ratio_map`` of the view.
    points : (P, 2) ndarray
    diameter_px : float

    Returns
    -------
    (P, 2) ndarray
    """
    near = refine_centres(ink, points, REACH_RADIUS_PER_DIAMETER * diameter_px, REACH_STEPS)
    return refine_centres(ratio, near, CENTRE_RADIUS_PER_DIAMETER * diameter_px,
                          iterations=30, tol_px=CENTRE_TOL_PX)


def dot_peaks(img, size_px, contrast, ring_px):
    """Ink dots as prominent peaks of the top-hat: local maxima that stand ``contrast`` grey
    levels above the median of a ring ``ring_px`` around them. Unlike thresholded regions, a
    dot on a dark band (the lip's border) stays separate from the band.

    Returns
    -------
    (K, 2) ndarray
    """
    return ink_peaks(ink_map(img, size_px), contrast, ring_px)


def ink_peaks(ink, contrast, ring_px):
    """``dot_peaks`` of a top-hat image already computed (``ink_map``), (K, 2)."""
    ink = cv2.GaussianBlur(ink, (0, 0), 1.0)
    peak = (ink >= cv2.dilate(ink, np.ones((5, 5), np.uint8))) & (ink > 0.5 * contrast)
    vs, us = np.nonzero(peak)
    if len(us) == 0:
        return np.zeros((0, 2))
    prominence = ink[vs, us] - np.median(ring_samples(ink, us, vs, ring_px), axis=1)
    keep = prominence >= contrast
    us, vs = us[keep], vs[keep]
    # Sub-pixel peaks (parabola through the neighbours along each axis).
    H, W = ink.shape
    inner = (us > 0) & (us < W - 1) & (vs > 0) & (vs < H - 1)
    out = np.column_stack([us, vs]).astype(float)
    u, v = us[inner], vs[inner]
    for axis, (lo, hi) in enumerate((((v, u - 1), (v, u + 1)), ((v - 1, u), (v + 1, u)))):
        out[inner, axis] += parabola_offset(ink[lo], ink[v, u], ink[hi])
    return out


def line_through(ink, points, ring_px):
    """How strongly a dark line runs through each point: the darker end of the most
    ink-dark opposite pair on a ring of ``ring_px`` around it, over the point's own darkness
    (``ink_map`` values), (K,) ndarray. About 1 on a line (an edge's dark rim, the closed
    mouth's line), well below it for a dot, also one at the end of a line (a mouth corner).

    Parameters
    ----------
    ink : (H, W) float32 ndarray
        ``ink_map`` of the view.
    points : (K, 2) ndarray
    ring_px : float
    """
    points = np.asarray(points, float).reshape(-1, 2)
    smooth = cv2.GaussianBlur(ink, (0, 0), 1.0)
    ring = ring_samples(smooth, points[:, 0], points[:, 1], ring_px)
    pairs = np.minimum(ring[:, :RING_SAMPLES // 2], ring[:, RING_SAMPLES // 2:]).max(axis=1)
    centre = ring_samples(smooth, points[:, 0], points[:, 1], 0.0)[:, 0]
    return pairs / np.maximum(centre, 1e-6)


def ring_samples(img, u, v, ring_px):
    """``img`` at ``RING_SAMPLES`` nearest pixels on a circle of ``ring_px`` around each
    point (clipped to the image), (K, RING_SAMPLES); sample k at angle 2 pi k / RING_SAMPLES,
    so samples k and k + RING_SAMPLES / 2 lie opposite."""
    ang = np.linspace(0, 2 * np.pi, RING_SAMPLES, endpoint=False)
    H, W = img.shape
    ru = np.clip(np.rint(np.asarray(u, float)[:, None] + ring_px * np.cos(ang)), 0, W - 1)
    rv = np.clip(np.rint(np.asarray(v, float)[:, None] + ring_px * np.sin(ang)), 0, H - 1)
    return img[rv.astype(int), ru.astype(int)]


def _local_peak(img, uv, radius):
    """Sub-pixel maximum of ``img`` within ``radius`` px of ``uv``."""
    u, v = int(round(uv[0])), int(round(uv[1]))
    H, W = img.shape
    y0, y1 = max(v - radius, 0), min(v + radius + 1, H)
    x0, x1 = max(u - radius, 0), min(u + radius + 1, W)
    win = img[y0:y1, x0:x1]
    iy, ix = np.unravel_index(np.argmax(win), win.shape)
    dx, dy = subpixel_peak(win, (ix, iy))
    return np.array([x0 + ix + dx, y0 + iy + dy])


def parabola_offset(before, peak, after):
    """Offset of the vertex of the parabola through three equally spaced samples from the
    middle one: ``(before - after) / (2 (before - 2 peak + after))``, 0 where the samples do
    not curve downward (no maximum). Vectorized; keeps the samples' dtype."""
    den = before - 2 * peak + after
    return np.where(den < 0, 0.5 * (before - after) / np.where(den < 0, den, -1), 0.0)


def subpixel_peak(score, loc):
    """Parabolic refinement of a maximum of ``score`` at the integer ``loc`` = (x, y):
    (dx, dy), each within half a pixel; 0 along an axis where ``loc`` is on the border."""
    x, y = loc
    dx = dy = 0.0
    if 0 < x < score.shape[1] - 1:
        dx = parabola_offset(score[y, x - 1], score[y, x], score[y, x + 1])
    if 0 < y < score.shape[0] - 1:
        dy = parabola_offset(score[y - 1, x], score[y, x], score[y + 1, x])
    return float(np.clip(dx, -0.5, 0.5)), float(np.clip(dy, -0.5, 0.5))


def peak_candidates(img, size_px, contrast):
    """Ink dots as prominent top-hat peaks (``dot_peaks``), strongest first, each with the
    area (px) of its own dark spot: the pixels within half a disc of the peak darker than
    half the peak's ink. Where dots sit on dark bands (short lips, where the mouth line and
    the vermilion border are close), thresholded blobs merge with the bands; peaks do not.

    Returns
    -------
    (K, 3) ndarray
        ``u, v, area``.
    """
    ink = ink_map(img, size_px)
    peaks = dot_peaks(img, size_px, contrast, size_px / TOPHAT_PER_DIAMETER)
    if len(peaks) == 0:
        return np.zeros((0, 3))
    H, W = ink.shape
    iu = np.clip(np.rint(peaks[:, 0]).astype(int), 0, W - 1)
    iv = np.clip(np.rint(peaks[:, 1]).astype(int), 0, H - 1)
    top = ink[iv, iu]
    r = int(np.ceil(size_px / 2))
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    disc = xx ** 2 + yy ** 2 <= r * r
    pad = np.pad(ink, r, mode="edge")
    windows = np.stack([pad[v:v + 2 * r + 1, u:u + 2 * r + 1] for u, v in zip(iu, iv,
                                                                               strict=True)])
    area = ((windows > 0.5 * top[:, None, None]) & disc).sum(axis=(1, 2))
    order = np.argsort(-top)
    return np.column_stack([peaks, area])[order]
