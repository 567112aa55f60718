"""The known layout of the marks: labelling the first frame's dots by fitting the model's
marker layout, which marks move together, and where a mark should be given its neighbours."""

from __future__ import annotations

import itertools

import numpy as np

from lipphys.core.marks import CORNER_TOL, N_LIP_MARKS, N_POINTS, lip_groups
from lipphys.observe.dots import (
    FIRST_TOPHAT_PX,
    TOPHAT_PER_DIAMETER,
    disc_px,
    find_dots,
    ink_map,
    ink_standout,
    line_through,
    peak_candidates,
)

#: Candidate dots closer than this (px) to the image's border or to the filled-in half of the
#: other view are artefacts: the top-hat sees the edge of the face against the wall as ink.
BORDER_PX = 12
#: A mark whose dot would lie farther than this many RMS residuals of the layout fit from its
#: place (at a dot's darkness) is not among the candidates -- a dot merged with a lip's rim is
#: neither blob nor peak -- and takes its place in the fitted layout: one-to-one, its
#: neighbours would otherwise each be shifted onto the next dot to fill it.
MISSING_SIGMA = 3.0
#: Top-hat discs, in dot diameters, with which the first frame is labelled (the best layout
#: fit wins): a whole dot must fit, but the mouth corner must stay apart from a dot on it.
LABEL_TOPHAT_PER_DIAMETER = (1.2, 1.4, 1.6)
#: How far above the lips' median height the nose's dot must lie, in interquartile ranges
#: of the lip marks' x (the mouth's spread, which a lip mark put on a stray spot far out
#: hardly changes). The nose mark sits on the nose's tip, above the median by at least 1.10
#: spreads on the surface subject's first frames (68 seeds) and 1.24-1.33 in the configured
#: world's (8 seeds), where the highest lip dot stands at most 0.40 and 0.60 above it (true
#: projections): halfway between. Above every lip mark alone is not enough: the highest
#: upper-lip dot passed for the nose while the layout fitted the rest, each upper-lip mark
#: a dot along.
NOSE_ABOVE_MOUTH_SPREADS = 0.85


def label_dots(dots, model_marks, yaw_range_deg=45.0, max_residual=0.2, return_misfit=False,
               darkness=None):
    """Find and label the 17 marks of one view among candidate dots, from the known layout.

    The 16 lip marks are matched to the model's marker nodes (``model_marks``, the layout of
    ``lipphys.model.mesh.MARKER_SITES``) seen from a range of yaw angles: for each, an affine map
    from the projected layout to the image and a one-to-one assignment (Hungarian) are
    alternated; the best fit wins. Extra candidates (shading, the mouth opening's edges) are
    simply left unassigned; with ``darkness``, a mark whose dot is not among the candidates
    takes its place in the fitted layout (``_fit_layout``). The nose is the strongest
    candidate that sits where a nose can be: above the fitted mouth, by
    ``NOSE_ABOVE_MOUTH_SPREADS`` of its spread above its median height, and within its
    width of the mouth's centre line.

    Parameters
    ----------
    dots : (K, 2) ndarray
        Candidates, strongest first (``find_dots``), K >= 17.
    model_marks : (16, 3) ndarray
        Marker nodes of the model (model coordinates: x right, y up, z forward).
    yaw_range_deg : float
    max_residual : float
        Largest acceptable RMS misfit, as a fraction of the mouth width.
    darkness : (K,) ndarray, optional
        How far each candidate's ink stands out (``ink_standout``): the assignment weighs
        it (``_fit_layout``).

    Returns
    -------
    (17, 2) ndarray
        Dots in mark order (16 = nose).
    misfit : float
        With ``return_misfit``: the layout fit's RMS residual, a fraction of the mouth width.
    """
    dots = np.asarray(dots, dtype=float)
    if len(dots) < N_POINTS:
        raise ValueError(f"found {len(dots)} ink dots, expected at least {N_POINTS}")
    # Try the strong candidates as the nose, the strongest first: a dark edge at the side of
    # the nose ball can sit as high as the nose mark, but it is fainter than ink.
    misfit = np.inf
    for k in range(min(len(dots), N_POINTS + 3)):
        nose = dots[k]
        rest = np.delete(dots, k, axis=0)
        dark = None if darkness is None else np.delete(darkness, k)
        # Every lip mark must take a dot while the nose is chosen: a lip mark free to go
        # unfound would let its own dot pass for the nose.
        misfit, lips = _fit_layout(rest, model_marks, yaw_range_deg, dark, allow_missing=False)
        width = np.ptp(lips[:, 0])
        spread = np.subtract(*np.percentile(lips[:, 0], [75, 25]))
        if misfit <= max_residual and \
                nose[1] < lips[:, 1].min() and \
                nose[1] < np.median(lips[:, 1]) - NOSE_ABOVE_MOUTH_SPREADS * spread and \
                abs(nose[0] - lips[:, 0].mean()) < width:
            if dark is not None:
                misfit, lips = _fit_layout(rest, model_marks, yaw_range_deg, dark)
            marks = np.concatenate([lips, nose[None]])
            return (marks, misfit) if return_misfit else marks
    if misfit > max_residual:
        raise ValueError(f"the dots do not match the marker layout (misfit {misfit:.2f} of "
                         f"the mouth width)")
    raise ValueError("no ink dot above the mouth where the nose mark should be")


def _fit_layout(cand, model_marks, yaw_range_deg, darkness=None, allow_missing=True):
    """Best affine + one-to-one fit of the lip-mark layout to candidate dots over yaw.

    The first assignment is by distance from the layout's place. With ``darkness`` (K,),
    each later one weighs a candidate's distance against how dark it is, as the negative
    log-likelihood of a mark's dot: a Gaussian misplacement as wide as the fit's current RMS
    residual, and a prior on being ink in proportion to the candidate's darkness against
    the median of the dots assigned (capped at 1). A subject's marks lie some pixels off
    the model's layout, and a knot of shading at a mark's place in the layout (faint, or on
    a dark band that runs through it, ``ink_standout``) would otherwise take the place of
    the mark's own dot beside it. A mark may then also go unassigned (``allow_missing``),
    at the cost of a dot ``MISSING_SIGMA`` residuals away: it takes its place in the fitted
    layout, and the misfit counts it that far off.

    Returns
    -------
    misfit : float
        RMS residual as a fraction of the fitted mouth width.
    lips : (16, 2) ndarray
        The assigned candidates in mark order (a mark not found: its place in the fit).
    """
    from scipy.optimize import linear_sum_assignment

    best = (np.inf, None)
    for yaw in np.radians(np.arange(-yaw_range_deg, yaw_range_deg + 1e-9, 5.0)):
        c, s = np.cos(yaw), np.sin(yaw)
        layout = np.column_stack([model_marks[:, 0] * c + model_marks[:, 2] * s,
                                  -model_marks[:, 1]])
        # Start: match the layout's extent to the strongest 16 candidates' extent.
        top = cand[:N_LIP_MARKS]
        scale = np.ptp(top, axis=0) / np.maximum(np.ptp(layout, axis=0), 1e-9)
        A = np.diag(scale)
        b = top.mean(0) - layout.mean(0) @ A
        rows = cols = sigma = None
        found = len(cand)
        for _ in range(8):
            pred = layout @ A + b
            dist = np.linalg.norm(pred[:, None] - cand[None], axis=2)
            cost = dist
            # (With fewer than three marks found the fit falls back to distance alone.)
            if darkness is not None and cols is not None and (cols < found).sum() >= 3:
                taken = cols < found
                sigma = max(np.sqrt((dist[rows[taken], cols[taken]] ** 2).mean()), 1.0)
                prior = np.clip(darkness / np.median(darkness[cols[taken]]), 1e-3, 1.0)
                cost = 0.5 * (dist / sigma) ** 2 - np.log(prior)[None]
                if allow_missing:  # a "not found" column per mark: a dot MISSING_SIGMA away
                    cost = np.hstack([cost, np.full((len(pred), len(pred)),
                                                    0.5 * MISSING_SIGMA ** 2)])
            rows, cols = linear_sum_assignment(cost)
            taken = cols < found
            if taken.sum() < 3:  # no affine map from fewer: keep the last
                continue
            X = np.column_stack([layout[rows[taken]], np.ones(taken.sum())])
            sol, *_ = np.linalg.lstsq(X, cand[cols[taken]], rcond=None)
            A, b = sol[:2], sol[2]
        pred = layout @ A + b
        width = np.ptp(pred[:, 0])
        taken = cols < found
        # A mark not found counts as MISSING_SIGMA off, so that labellings stay comparable.
        off = np.full(len(rows), (MISSING_SIGMA * (sigma or 0.0)) ** 2)
        off[taken] = ((pred[rows[taken]] - cand[cols[taken]]) ** 2).sum(axis=1)
        res = np.sqrt(off.mean()) / max(width, 1e-9)
        if res < best[0]:
            marks = pred.copy()  # rows are the marks in order
            marks[rows[taken]] = cand[cols[taken]]
            best = (res, marks)
    return best


def label_first_frame(img, model_marks, contrast, edge, max_line_ratio=1.0,
                      first_size_px=FIRST_TOPHAT_PX):
    """The 17 marks in the first frame of one view, and the size of its dots: the labelling
    of ``first_frame_tries`` that fits the marker layout best (parameters as there).

    Returns
    -------
    start : (17, 2) ndarray
    diameter : float
        Median dot diameter (px).
    """
    _, start, diameter = first_frame_tries(img, model_marks, contrast, edge, max_line_ratio,
                                           first_size_px)[0]
    return start, diameter


def first_frame_tries(img, model_marks, contrast, edge, max_line_ratio=1.0,
                      first_size_px=FIRST_TOPHAT_PX):
    """The ways of labelling the 17 marks in the first frame of one view, the best fit first.

    A first pass with a generous top-hat measures the dots' diameter d (from dark blobs, or
    where too few blobs stand apart, from prominent peaks, ``peak_candidates``). The top-hat must
    then be small enough to separate a mouth-corner dot from the dark corner it touches, yet
    large enough to hold a whole dot: the labelling is repeated with discs of 1.2, 1.4 and
    1.6 d, each with the blobs and with the peaks as candidates (a dot merged with the mouth's
    dark corner is no compact blob, but it is a prominent peak): each is a labelling. Alone,
    a view keeps the one whose dots fit the marker layout best; with the other view, the
    two views choose together (``lipphys.observe.agree.most_agreeing``). Candidates through
    which a dark line runs (``line_through`` at ``max_line_ratio`` or more: knots of shading
    on the closed mouth's line) are left out: the layout fit has nothing else to tell them
    from a dot, and where a subject's marks lie off the model's layout it takes a knot at the
    layout's place over the dot beside it.

    Parameters
    ----------
    img : (H, W) float32 ndarray
        The view image.
    model_marks : (16, 3) ndarray
    contrast : float
        ``dot_contrast`` (grey levels).
    edge : int
        Column where the filled-in other half begins.
    max_line_ratio : float
        1 leaves the line test off.

    Returns
    -------
    list of (misfit, start, diameter)
        The layout fit's RMS residual (a fraction of the mouth width), the (17, 2) marks and
        the median dot diameter (px) of each labelling, the least misfit first (at least
        one: the first pass's where no disc gives one).

    Raises
    ------
    ValueError
        Where the first pass finds no labelling (``label_dots``).
    """
    H, W = img.shape

    def attempt(size, peaks=False):
        cand = (peak_candidates(img, size, contrast)[:3 * N_POINTS] if peaks else
                find_dots(img, n_dots=2 * N_POINTS, contrast=contrast, size_px=size,
                          return_area=True))
        # Dark features cut by the image's border or by the filled-in other half are
        # artefacts (the top-hat sees the edge of the face against the wall as ink).
        b = BORDER_PX
        cand = cand[(np.abs(cand[:, 0] - edge) > b) & (cand[:, 0] > b) & (cand[:, 0] < W - 1 - b)
                    & (cand[:, 1] > b) & (cand[:, 1] < H - 1 - b)]
        ink = ink_map(img, size)
        ring = size / TOPHAT_PER_DIAMETER
        on_line = line_through(ink, cand[:, :2], ring)
        if max_line_ratio < 1.0:
            cand, on_line = cand[on_line < max_line_ratio], on_line[on_line < max_line_ratio]
        start, misfit = label_dots(cand[:, :2], model_marks, return_misfit=True,
                                   darkness=ink_standout(ink, cand[:, :2], ring, on_line))
        rows = [int(np.argmin(np.linalg.norm(cand[:, :2] - p, axis=1))) for p in start]
        return misfit, start, 2 * np.sqrt(np.median(cand[rows, 2]) / np.pi)

    # The dots' size from dark blobs; where too few stand apart (dots merged with the dark
    # bands of short lips), from prominent top-hat peaks.
    try:
        first = attempt(first_size_px)
    except ValueError:
        first = attempt(first_size_px, peaks=True)
    diameter = first[2]
    sizes = sorted({disc_px(f, diameter) for f in LABEL_TOPHAT_PER_DIAMETER})
    tries = []
    # Both kinds of candidate at every size: a dot merged with the mouth's dark corner is no
    # compact blob, but it is a prominent peak.
    for size, as_peaks in itertools.product(sizes, (False, True)):
        try:
            tries.append(attempt(size, as_peaks))
        except ValueError:
            continue
    return sorted(tries, key=lambda m: m[0]) if tries else [first]


def motion_neighbours(model_marks, tol=CORNER_TOL):
    """For each mark, the marks that move with it, from the model's marker layout.

    A lip mark moves with its own lip (the lower one follows the jaw, the upper one does not);
    a mouth corner with both; the nose with the upper lip (the head's motion).

    Parameters
    ----------
    model_marks, tol
        As ``lipphys.core.marks.lip_groups``, which says which lip each mark is on.

    Returns
    -------
    list of 17 int ndarrays
        Index 16 is the nose.
    """
    y = np.asarray(model_marks, float)[:, 1]
    upper, lower, _ = lip_groups(model_marks, tol)
    out = []
    for p in range(len(y)):
        group = upper if y[p] > tol else lower if y[p] < -tol else np.concatenate([upper, lower])
        out.append(group[group != p])
    return out + [upper]


def layout_misfit(first, now, p, neighbours, exclude=()):
    """Distance (px) of mark ``p`` from where its neighbours' affine motion since the first
    frame puts it; NaN with fewer than three usable neighbours.

    Parameters
    ----------
    first, now : (P, 2) ndarray
        All marks in the first frame and now (NaN = not tracked).
    p : int
    neighbours : (N,) int ndarray
        The marks that move with ``p``.
    exclude : tuple of int
        Marks not to use (the ones in question).
    """
    nb = [q for q in neighbours if q not in exclude and np.isfinite(now[q]).all()]
    if len(nb) < 3:
        return np.nan
    return float(np.linalg.norm(carry_along(first[nb], now[nb], first[p]) - now[p]))


def carry_along(before, after, point, min_spread=0.25, affine=True):
    """Where ``point`` has gone if it moved as its neighbours did.

    The least-squares affine map of the neighbours from ``before`` to ``after`` (it follows the
    stretch of an opening mouth, which a mean shift misses). Where they lie nearly along a
    line (a lip's marks painted along its vermilion), the affine map's stretch across the
    line is not determined: their mean shift and the stretch along the line
    (``line_carry``), none across it. Fewer than three: their mean shift.

    Parameters
    ----------
    before, after : (N, 2) ndarray
        The neighbours' positions then and now.
    point : (2,) ndarray
        The point's position then.
    min_spread : float
        Smallest ratio of the neighbours' two spreads (singular values) for the affine map.
    affine : bool
        False: their mean shift only (for a point far outside them, as the nose is from the
        lips, where an affine map extrapolates wildly).

    Returns
    -------
    (2,) ndarray
    """
    before, after = np.asarray(before, float), np.asarray(after, float)
    point = np.asarray(point, float)
    mean_b, mean_a = before.mean(axis=0), after.mean(axis=0)
    if affine and len(before) >= 3:
        _, sv, vt = np.linalg.svd(before - mean_b, full_matrices=False)
        if sv[1] > min_spread * sv[0]:
            A, *_ = np.linalg.lstsq(before - mean_b, after - mean_a, rcond=None)
            return mean_a + (point - mean_b) @ A
        if sv[0] > 0:
            return line_carry(before, after, point, along=vt[0])
    return point + mean_a - mean_b


def line_carry(before, after, point, along=None):
    """``point`` carried by the stretch of the line its neighbours lie along, and their mean
    shift: a lip widens and narrows along its vermilion, and the marks along it tell nothing
    of a stretch across the line (a uniform scale would thicken the lip as it widens); the
    turn a few marks on a curve show is mostly their own bending, which, carried out to a
    mark beyond them, would throw it off.

    The line is the neighbours' principal direction ``d`` in ``before``; its stretch is the
    least-squares ratio ``k = sum x_i y_i / sum x_i^2`` of the centred positions along
    ``d`` after (``y_i``) to before (``x_i``).

    Parameters
    ----------
    before, after : (N, 2) ndarray
        At least two distinct positions.
    point : (2,) ndarray
    along : (2,) ndarray, optional
        ``d``, where the caller has it already (``carry_along``'s SVD).

    Returns
    -------
    (2,) ndarray
    """
    mean_b, mean_a = before.mean(axis=0), after.mean(axis=0)
    centred = before - mean_b
    if along is None:
        along = np.linalg.svd(centred, full_matrices=False)[2][0]
    x = centred @ along
    stretch = (x @ ((after - mean_a) @ along)) / (x @ x)
    offset = np.asarray(point, float) - mean_b
    return mean_a + offset + (stretch - 1.0) * (offset @ along) * along
