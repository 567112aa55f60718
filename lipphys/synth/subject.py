"""A subject whose lips the model does not share: a smooth high-resolution surface of its own.

The lips are an analytic surface ``P(theta, tau)`` in head coordinates (mm; x to the
subject's left, y up, z out of the face, origin at the centre of the mouth): ``theta`` runs
around the mouth (0 = the corner at +x, pi/2 the top centre), ``tau`` across the lip from the
outer vermilion border (0) over the front and the line where the lips meet (about 0.75) into
the mouth (1). It carries anatomy the coarse model cannot represent -- the cupid's bow and
the philtral dip of the upper border, the vermilion ridge (white roll) along the border, the
tubercle of the upper lip -- and subject-specific asymmetry. It is sampled on its own grid
(``N_THETA x N_TAU``, offset from every model node) for rendering and for point-to-surface
distances; its values at any parameters come from the formula, so the correspondence from
the model's nodes to the true lips is defined once, by parametric coordinates
(``NODE_TAU``), and used only for scoring.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from lipphys.model import mesh
from lipphys.synth.unfilmable import Unfilmable

#: The surface's own sampling: around the mouth and across the lip (4125 vertices, 20.2x the
#: model's 204 nodes; at 157 x 33, 25x, the footage took 1 s longer to render).
N_THETA, N_TAU = 125, 33
#: Across-lip profile: radial offset from the mouth line (in lip heights) and depth (in lip
#: depths), at control values of tau; a smooth spline in between.
_TAU_K = np.array([0.0, 0.08, 0.25, 0.45, 0.62, 0.75, 0.88, 1.0])
_R_K = np.array([1.0, 0.93, 0.72, 0.42, 0.17, 0.0, -0.08, -0.12])
_Z_K = np.array([0.0, 0.30, 0.78, 1.0, 0.85, 0.55, 0.15, -0.25])


@cache
def _profile_splines():
    """The across-lip profile's radial and depth splines through the control values (made
    when a surface is first built: importing scipy.interpolate costs half a second of every
    start of the workflow and of every job that never builds one)."""
    from scipy.interpolate import CubicSpline

    return CubicSpline(_TAU_K, _R_K), CubicSpline(_TAU_K, _Z_K)


#: Where the model's rows sit across the true lip (outer border, front, inner front, the
#: inside ridge, into the mouth): midway between the surface's own tau samples, so that no
#: model node falls on a surface vertex.
NODE_TAU = (np.array([0.5, 8.5, 14.5, 20.5, 24.5, 29.5]) / (N_TAU - 1))
#: Bisection steps that put an ink dot's rings at their distance from its mark on the lips
#: (``decal_params``: to 4 / 2**10 of the guess, 5 um), and the farthest each point may go,
#: in multiples of the tangent plane's guess (where the lip curves most within a dot, the
#: guess falls up to a third short).
DECAL_STEPS = 10
DECAL_MAX_SCALE = 4.0
#: Least distance (mm) of an ink mark from its marker site on the rest lips: painted near the
#: site, never on it.
MIN_SITE_OFFSET_MM = 0.35


def anatomy(rng, asymmetry_mm):
    """The subject's measurements, drawn once from the seed (mm).

    Mouth about 46 mm from corner to corner, upper vermilion about 8.5 mm and lower about
    10 mm high at the midline (adult anthropometry), with per-subject variation and
    left-right asymmetry.

    Returns
    -------
    dict of float
    """
    g = rng.normal(size=10)
    return {
        "half_width": 23.0 * (1 + 0.04 * g[0]),
        "upper_height": 8.5 * (1 + 0.08 * g[1]),
        "lower_height": 10.0 * (1 + 0.08 * g[2]),
        "upper_depth": 9.0 * (1 + 0.08 * g[3]),
        "lower_depth": 10.0 * (1 + 0.08 * g[4]),
        "opening": 1.2,
        "bow_mm": 1.3 * (1 + 0.2 * g[5]), "bow_x": 6.0 * (1 + 0.1 * g[6]),
        "philtrum_dip_mm": 0.9, "ridge_mm": 0.5, "tubercle_mm": 1.5 * (1 + 0.2 * g[7]),
        # Asymmetry: one side a little wider, one corner a little higher.
        "width_asym": asymmetry_mm * g[8] / 25.0, "corner_lift": asymmetry_mm * g[9],
    }


def lip_surface(theta, tau, a):
    """The rest lips at parameters ``(theta, tau)``, (..., 3) head mm.

    Parameters
    ----------
    theta, tau : ndarray
        Broadcastable parameters.
    a : dict
        From ``anatomy``.
    """
    theta, tau = np.broadcast_arrays(np.asarray(theta, float), np.asarray(tau, float))
    c, s = np.cos(theta), np.sin(theta)
    upper = s > 0
    side = 1.0 + a["width_asym"] * np.sign(c)
    x_line = a["half_width"] * side * c
    y_line = 0.5 * a["opening"] * s * np.where(upper, 1.0, 1.2)
    # Lip height along the mouth: full at the midline, small but not zero at the corners;
    # the upper border rises in the cupid's bow and dips at the philtrum.
    base = np.where(upper, a["upper_height"], a["lower_height"])
    h = base * (0.15 + 0.85 * np.abs(s) ** 1.2)
    xb = x_line / a["bow_x"]
    bow = a["bow_mm"] * (np.exp(-((xb - 1) / 0.5) ** 2) + np.exp(-((xb + 1) / 0.5) ** 2)) \
        - a["philtrum_dip_mm"] * np.exp(-(x_line / 2.5) ** 2)
    h = h + np.where(upper, bow * np.abs(s), 0.0)
    # In-plane outward normal of the mouth line (an ellipse's gradient).
    nx, ny = c / a["half_width"], s / max(a["opening"], 1e-6)
    norm = np.hypot(nx, ny)
    nx, ny = nx / norm, ny / norm
    r_spline, z_spline = _profile_splines()
    r = r_spline(tau) * h
    depth = np.where(upper, a["upper_depth"], a["lower_depth"])
    depth = depth * (0.12 + 0.88 * np.abs(s) ** 1.5)
    z = depth * z_spline(tau) - 0.25 * a["upper_depth"] * c ** 2
    # The white roll along the border, and the upper lip's tubercle at its front.
    z = z + a["ridge_mm"] * np.exp(-((tau - 0.04) / 0.03) ** 2)
    z = z + np.where(upper, a["tubercle_mm"] * np.exp(-(x_line / 5.0) ** 2)
                     * np.exp(-((tau - 0.45) / 0.15) ** 2), 0.0)
    y = y_line + ny * r + a["corner_lift"] * np.maximum(c, 0) ** 4
    return np.stack([x_line + nx * r, y, z], axis=-1)


def surface_grid():
    """The surface's own sampling: parameters (V, 2) and triangles (F, 3).

    ``theta`` samples are offset by 0.37 of a step (never on ``2 pi k / 32``), ``tau``
    samples are ``i / (N_TAU - 1)``; the ring closes around the mouth.
    """
    theta = 2 * np.pi * (np.arange(N_THETA) + 0.37) / N_THETA
    tau = np.arange(N_TAU) / (N_TAU - 1)
    T, U = np.meshgrid(theta, tau, indexing="ij")
    params = np.column_stack([T.ravel(), U.ravel()])
    i, j = np.meshgrid(np.arange(N_THETA), np.arange(N_TAU - 1), indexing="ij")
    a = i * N_TAU + j
    b = ((i + 1) % N_THETA) * N_TAU + j
    faces = np.concatenate([np.stack([a, b, b + 1], -1).reshape(-1, 3),
                            np.stack([a, b + 1, a + 1], -1).reshape(-1, 3)])
    return params, faces


def grid_barycentric(params):
    """Where parameters fall on the surface's own triangles (``surface_grid``): each point's
    three vertices and weights, so that ``(points[idx] * w[..., None]).sum(-2)`` lies on the
    triangulated surface however it is posed.

    Parameters
    ----------
    params : (..., 2) ndarray
        ``theta`` (any real: the ring closes), ``tau`` (clipped to 0..1).

    Returns
    -------
    idx : (..., 3) int ndarray
    w : (..., 3) ndarray
    """
    params = np.asarray(params, float)
    fi = params[..., 0] * N_THETA / (2 * np.pi) - 0.37
    fj = np.clip(params[..., 1], 0.0, 1.0) * (N_TAU - 1)
    i0, j = np.floor(fi).astype(int), np.minimum(np.floor(fj).astype(int), N_TAU - 2)
    fs, fu = fi - i0, fj - j
    a = np.mod(i0, N_THETA) * N_TAU + j
    b = np.mod(i0 + 1, N_THETA) * N_TAU + j
    # Each grid cell is the triangles (a, b, b+1) and (a, b+1, a+1) (``surface_grid``).
    lower = fu <= fs
    idx = np.where(lower[..., None], np.stack([a, b, b + 1], -1),
                   np.stack([a, b + 1, a + 1], -1))
    w = np.where(lower[..., None], np.stack([1 - fs, fs - fu, fu], -1),
                 np.stack([1 - fu, fs, fu - fs], -1))
    return idx, w


def grid_point(points, params):
    """Points of the triangulated surface (grid vertices ``points (V, 3)``, ``surface_grid``
    order) at ``params (..., 2)``, (..., 3); of several frames' surfaces with ``points (T,
    V, 3)`` and ``params (T, ..., 2)``, each frame's parameters on its own surface."""
    idx, w = grid_barycentric(params)
    points = np.asarray(points)
    if points.ndim == 2:
        at = points[idx]
    else:
        at = points[np.arange(len(points)).reshape((-1,) + (1,) * (idx.ndim - 1)), idx]
    return (at * w[..., None]).sum(-2)


def params_nearest(points, params, targets, steps=4):
    """Parameters whose point of the triangulated surface lies nearest each target: Gauss-
    Newton from ``params``, (M, 2). The formula's point at a mark's parameters lies off the
    surface's triangles by the grid's sag (and at the mouth's corners, where the grid's
    cells are long and thin, beside them too); this is where the triangles pass it.

    Parameters
    ----------
    points : (V, 3) or (T, V, 3) ndarray
        Grid vertices (of T frames' surfaces).
    params : (M, 2) ndarray
        Where to start (the same for every frame).
    targets : (M, 3) or (T, M, 3) ndarray

    Returns
    -------
    (M, 2) or (T, M, 2) ndarray
    """
    targets = np.asarray(targets, float)
    p = np.array(np.broadcast_to(np.asarray(params, float), targets.shape[:-1] + (2,)))
    h = np.array([1e-3 * np.pi / N_THETA, 1e-3 / (N_TAU - 1)])
    for _ in range(steps):
        r = grid_point(points, p) - targets
        J = np.stack([(grid_point(points, p + h * e) - grid_point(points, p - h * e)) / (2 * h[k])
                      for k, e in enumerate(np.eye(2))], -1)
        p -= np.einsum("...ij,...j->...i", np.linalg.pinv(J), r)
    return p


def decal_params(mark_params, points, radius, rings, sides):
    """An ink dot on the lips: the parameters of a disc of ``radius`` (mm) around each mark
    on the surface (``rings`` rings of ``sides`` points, the centre first; each point in its
    direction in the tangent plane at the mark, at its ring's distance from the mark on the
    surface), so that the ink follows the lip's curve, as ink on skin does (a flat disc in
    the tangent plane sinks into the lip where it curves up around the mark).

    Parameters
    ----------
    mark_params : (M, 2) or (T, M, 2) ndarray
    points : (V, 3) or (T, V, 3) ndarray
        The surface's grid vertices (``surface_grid`` order), as posed (in T frames, each
        with its marks' parameters).
    radius : float
    rings, sides : int

    Returns
    -------
    ([T,] M, 1 + rings * sides, 2) ndarray
    """
    mark_params = np.asarray(mark_params, float)
    steps = np.array([np.pi / N_THETA, 0.5 / (N_TAU - 1)])  # half a cell each way

    def at(params):
        return grid_point(points, params)

    tangents = np.stack([(at(mark_params + steps * e) - at(mark_params - steps * e))
                         / (2 * steps[k]) for k, e in enumerate(np.eye(2))], -1)  # (M, 3, 2)
    e1 = tangents[..., 0] / np.linalg.norm(tangents[..., 0], axis=-1, keepdims=True)
    e2 = tangents[..., 1] - (tangents[..., 1] * e1).sum(-1, keepdims=True) * e1
    e2 /= np.linalg.norm(e2, axis=-1, keepdims=True)
    ang = 2 * np.pi * np.arange(sides) / sides
    rho = radius * np.arange(1, rings + 1) / rings
    offsets = (rho[:, None, None] * np.stack([np.cos(ang), np.sin(ang)], -1)).reshape(-1, 2)
    plane = offsets[:, :1] * e1[..., None, :] + offsets[:, 1:] * e2[..., None, :]  # (M,K,3)
    dparams = np.einsum("...ij,...kj->...ki", np.linalg.pinv(tangents), plane)
    # The tangent plane gives each point's direction; its distance from the mark is then
    # made the ring's, on the lips themselves (by bisection: within a dot the lip curves on
    # about a millimetre at the white roll and folds at the corners, where the plane is far
    # off and the distance need not grow steadily along the direction).
    centre = at(mark_params)[..., None, :]
    want = np.repeat(rho, sides)

    def reach(scale):
        return np.linalg.norm(at(mark_params[..., None, :] + scale[..., None] * dparams)
                              - centre, axis=-1)

    lo, hi = np.zeros(want.shape), np.full(want.shape, DECAL_MAX_SCALE)
    for _ in range(DECAL_STEPS):
        mid = 0.5 * (lo + hi)
        short = reach(mid) < want
        lo, hi = np.where(short, mid, lo), np.where(short, hi, mid)
    return np.concatenate([mark_params[..., None, :],
                           mark_params[..., None, :] + (0.5 * (lo + hi))[..., None] * dparams],
                          axis=-2)


def node_params():
    """Parameters of the model's ring nodes on the true lips, (192, 2): ring column k at
    ``theta = 2 pi k / 32``, row j at ``NODE_TAU[j]``."""
    k, j = np.divmod(np.arange(mesh.N_LIP_NODES), mesh.N_ACROSS)
    return np.column_stack([2 * np.pi * k / mesh.N_RING, NODE_TAU[j]])


def mark_jitter(rng, a, n_marks, spread_mm=0.8):
    """The painter's hand: how far off its site each mark is meant to go, about
    ``spread_mm`` along and across the lip, (n_marks, 2) in ``theta, tau``.

    Drawn before the lips' shape field and the performance, and so before anyone knows
    where the marks will end up (``mark_params``)."""
    d_theta = rng.normal(scale=spread_mm / a["half_width"], size=n_marks)
    d_tau = rng.normal(scale=spread_mm / 10.0, size=n_marks)
    return np.column_stack([d_theta, d_tau])


def mark_params(marker_nodes, jitter, a, min_spacing_mm, views, max_view_deg, blocked=None):
    """Where the ink marks are painted: near the model's marker sites, as a person would
    put them, but not on them (at least ``MIN_SITE_OFFSET_MM`` away) -- each off by its
    ``jitter``, kept on the vermilion (tau in 0.04..0.7), no two closer
    than ``min_spacing_mm`` centre to centre on the rest lips (a person leaves room between
    dots so that each stays a dot of its own; on real-sized lips the model's sites crowd at
    the corners and across the closed mouth), and each where every view sees the lips
    within ``max_view_deg`` of their normal (the paper, section 3: points "visible over a
    reasonable range of head rotation from both perspectives"; on real-sized lips the
    vermilion next to its border faces up or down, and a corner faces one view only).

    These are met by moving the jittered marks as little as possible (least squares in
    mm along and across the lip, ``scipy.optimize.least_squares``); where they cannot be
    met on the vermilion, ``Unfilmable`` says which marks.

    Parameters
    ----------
    marker_nodes : (16,) int ndarray
    jitter : (16, 2) ndarray
        From ``mark_jitter``.
    a : dict
        From ``anatomy``.
    min_spacing_mm : float
    views : FilmedViews, or (K, 3) ndarray
        What the views see (the lips as filmed), or unit directions from the mouth to each
        view's centre of projection (head axes: the rest lips, ``RestViews``).
    max_view_deg : float
    blocked : callable, optional
        ``(P, 2) -> (P,)`` bool: whether the lips hide the place from some view (a ray
        test on the lips as filmed). A mark they hide is moved to the nearest place they do
        not (``PaintRules.clear_of``), as a person checking the marks in the rig's monitors
        would; one no place within reach clears is an error.

    Returns
    -------
    (16, 2) ndarray
        ``theta, tau`` of each mark.
    """
    from scipy.optimize import least_squares

    half_width = a["half_width"]
    p = node_params()[marker_nodes]
    d_theta, d_tau = np.asarray(jitter, float).T
    # Away from the site itself (kept below in mm: near a corner theta hardly moves it).
    least = MIN_SITE_OFFSET_MM / half_width
    d_theta = np.where(np.abs(d_theta) < least, np.sign(d_theta + 1e-12) * least, d_theta)
    wanted = np.column_stack([p[:, 0] + d_theta, np.clip(p[:, 1] + d_tau, 0.04, 0.7)])
    # Parameter steps in about-mm units: theta by the half width, tau by a lip height.
    unit = np.array([half_width, 10.0])
    if not hasattr(views, "cosines"):
        views = RestViews(a, views)
    rules = PaintRules(a, p, min_spacing_mm, views, max_view_deg)

    def residuals(x):
        # x: (..., 32), every rule vectorized over the leading axes (the Jacobian's batch).
        params = x.reshape(x.shape[:-1] + (-1, 2))
        return np.concatenate([((params - wanted) * unit).reshape(x.shape),
                               100.0 * rules.crowding(params), 100.0 * rules.on_site(params),
                               100.0 * rules.unseen(params)], axis=-1)

    lo = np.column_stack([np.full(len(wanted), -np.inf), np.full(len(wanted), 0.04)]).ravel()
    hi = np.column_stack([np.full(len(wanted), np.inf), np.full(len(wanted), 0.7)]).ravel()

    def jacobian(x):
        # Forward differences with scipy's step, all 32 steps in one batched evaluation of
        # the rules (scipy's own differences evaluate them once a step, most of the
        # painting's time).
        h = np.sqrt(np.finfo(float).eps) * np.maximum(1.0, np.abs(x))
        h = np.where(x + h > hi, -h, h)
        steps = x + np.diag(h)
        return ((residuals(steps) - residuals(x)) / h[:, None]).T

    # Each round starts every mark at the nearest place both views see (the view test is
    # far from convex: on the upper lip's midline only a narrow band across the lip faces
    # both, and the solver stalls outside it), from where the last round left it.
    marks = wanted
    for _ in range(3):
        start = rules.nearest_seen(marks, unit)
        marks = least_squares(residuals, start.ravel(), jac=jacobian,
                              bounds=(lo, hi)).x.reshape(-1, 2)
        if not rules.unseen(marks).any():
            break
    if blocked is not None:
        marks = rules.clear_of(marks, unit, blocked)
        hidden = blocked(marks)
        if hidden.any():
            raise Unfilmable(f"ink marks {np.flatnonzero(hidden).tolist()} are hidden from a "
                             f"view by the lips themselves wherever they could be painted "
                             f"near their sites: check the rig (rig.azimuth_deg, rig.mirror)")
    rules.check(marks)
    return marks


class RestViews:
    """The views' cosines to the rest lips' normals (``surface_normals``), each view a fixed
    direction from the mouth (head axes, (K, 3) unit)."""

    def __init__(self, a, view_dirs):
        self.a, self.view_dirs = a, np.asarray(view_dirs, float).reshape(-1, 3)

    def cosines(self, params):
        """(..., 2) parameters -> (..., K) cosines."""
        return surface_normals(params, self.a) @ self.view_dirs.T


class FilmedViews:
    """The views' cosines to the lips as filmed: the normal of ``points(params)`` (world
    mm, central differences, turned to face ``outward``) against the direction from the
    point to each centre of projection.

    Parameters
    ----------
    points : callable
        ``(..., 2) -> (..., 3)`` world mm (``SurfaceSubject.filmed``).
    centres : (K, 3) ndarray
        The views' centres of projection, world mm.
    outward : (3,) ndarray
        Out of the face (the head's z axis in world coordinates).
    """

    def __init__(self, points, centres, outward, step=1e-4):
        self.points, self.step = points, step
        self.centres = np.asarray(centres, float).reshape(-1, 3)
        self.outward = np.asarray(outward, float)

    def cosines(self, params):
        """(..., 2) parameters -> (..., K) cosines."""
        params = np.asarray(params, float)
        h = self.step
        both = np.stack([params + [h, 0], params - [h, 0], params + [0, h], params - [0, h],
                         params])
        q = self.points(both)
        n = np.cross(q[0] - q[1], q[2] - q[3])
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        n *= np.where(n @ self.outward < 0, -1.0, 1.0)[..., None]
        to = self.centres - q[4][..., None, :]  # (..., K, 3)
        return (n[..., None, :] * to).sum(-1) / np.linalg.norm(to, axis=-1)


class PaintRules:
    """The rules a painted mark keeps (``mark_params``), each as a shortfall that is 0 where
    it is kept: spacing (mm, per pair), offset from its site (mm) and the worst view's
    cosine (in lip heights' worth of mm, x 10), as functions of the marks' ``(theta, tau)``
    (M, 2); ``nearest_seen`` finds a place that keeps the last two, ``check`` says which
    marks break one. ``views`` is a ``RestViews`` or ``FilmedViews``."""

    def __init__(self, a, site_params, min_spacing_mm, views, max_view_deg):
        self.a, self.min_spacing_mm, self.max_view_deg = a, min_spacing_mm, max_view_deg
        self.sites = lip_surface(site_params[:, 0], site_params[:, 1], a)
        self.pairs = np.triu_indices(len(site_params), 1)
        self.views = views
        self.min_cos = np.cos(np.radians(max_view_deg))

    def crowding(self, params):
        pts = lip_surface(params[..., 0], params[..., 1], self.a)
        i, j = self.pairs
        return np.maximum(self.min_spacing_mm
                          - np.linalg.norm(pts[..., i, :] - pts[..., j, :], axis=-1), 0.0)

    def on_site(self, params):
        # Near a corner a step in theta hardly moves the point: the offset is kept in mm.
        off = np.linalg.norm(lip_surface(params[..., 0], params[..., 1], self.a) - self.sites,
                             axis=-1)
        return np.maximum(MIN_SITE_OFFSET_MM - off, 0.0)

    def unseen(self, params):
        cos = self.views.cosines(params)
        return 10.0 * np.maximum(self.min_cos - cos.min(axis=-1), 0.0)

    def _places(self, wanted, unit, reach_mm, margin):
        """Places around each wanted mark (within ``reach_mm`` along the lip, across the
        vermilion), (M, G, 2); whether each keeps the view and site rules, (M, G); and its
        distance from the wanted place in ``unit`` mm, (M, G)."""
        d_theta = np.linspace(-reach_mm, reach_mm, 41) / unit[0]
        taus = np.linspace(0.04, 0.7, 67)
        T, U = np.meshgrid(d_theta, taus, indexing="ij")
        grid = np.stack([wanted[:, 0, None] + T.ravel(),
                         np.broadcast_to(U.ravel(), (len(wanted), U.size))], -1)
        cos = self.views.cosines(grid.reshape(-1, 2)).min(axis=1)
        off_site = np.linalg.norm(lip_surface(grid[..., 0], grid[..., 1], self.a)
                                  - self.sites[:, None], axis=2)
        seen = (cos.reshape(len(wanted), -1) >= self.min_cos + margin) & \
            (off_site > MIN_SITE_OFFSET_MM + 0.05)
        return grid, seen, np.linalg.norm((grid - wanted[:, None]) * unit, axis=2)

    def nearest_seen(self, wanted, unit, reach_mm=5.0, margin=0.02):
        """For each wanted mark, the nearest place (in ``unit`` mm along and across the lip,
        within ``reach_mm`` along it, on the vermilion, off its site by more than
        ``MIN_SITE_OFFSET_MM``) where every view sees the lips at a cosine of at least
        ``min_cos + margin``; the wanted place itself where there is none.

        Parameters
        ----------
        wanted : (M, 2) ndarray
            ``theta, tau`` of the marks.
        unit : (2,) ndarray
            mm per unit of theta and of tau.

        Returns
        -------
        (M, 2) ndarray
        """
        grid, seen, dist = self._places(wanted, unit, reach_mm, margin)
        best = np.argmin(np.where(seen, dist, np.inf), axis=1)
        out = grid[np.arange(len(wanted)), best]
        return np.where(seen.any(axis=1)[:, None], out, wanted)

    def clear_of(self, marks, unit, blocked, reach_mm=5.0, margin=0.02, batch=64):
        """Each mark that a view cannot see for the lips in the way (``blocked``) moved to
        the nearest place that keeps the other rules (``nearest_seen``'s, and the spacing
        from every other mark) and that no view's ray to it crosses the lips.

        Parameters
        ----------
        marks : (M, 2) ndarray
        unit : (2,) ndarray
        blocked : callable
            ``(P, 2) -> (P,)`` bool: some view's ray to the place crosses the lips.

        Returns
        -------
        (M, 2) ndarray
            Marks no place could clear stay where they were (``check`` does not see them:
            the caller's ``blocked`` does).
        """
        out = np.array(marks, float)
        for i in np.flatnonzero(blocked(out)):
            grid, seen, dist = self._places(out[i:i + 1], unit, reach_mm, margin)
            grid, seen, dist = grid[0], seen[0], dist[0]
            rest = np.delete(out, i, 0)
            others = lip_surface(rest[:, 0], rest[:, 1], self.a)
            pts = lip_surface(grid[:, 0], grid[:, 1], self.a)
            apart = (np.linalg.norm(pts[:, None] - others[None], axis=2)
                     >= self.min_spacing_mm).all(axis=1)
            order = np.flatnonzero(seen & apart)
            order = order[np.argsort(dist[order], kind="stable")]
            for k in range(0, len(order), batch):
                chunk = order[k:k + batch]
                clear = ~blocked(grid[chunk])
                if clear.any():
                    out[i] = grid[chunk[np.argmax(clear)]]
                    break
        return out

    def check(self, marks):
        """Raise ``Unfilmable`` naming the marks that break a rule (5 % of the spacing, a
        degree of the view angle, 5 % of the site offset of slack)."""
        short = self.crowding(marks) > 0.05 * self.min_spacing_mm
        if short.any():
            i, j = self.pairs
            pairs = ", ".join(f"{i[k]}-{j[k]}" for k in np.flatnonzero(short))
            raise Unfilmable(f"the ink marks cannot be kept {self.min_spacing_mm} mm apart on "
                             f"the vermilion (marks {pairs}): speaker.min_mark_spacing_mm too "
                             f"large for these lips")
        slack = 10.0 * (self.min_cos - np.cos(np.radians(self.max_view_deg + 1.0)))
        hidden = self.unseen(marks) > slack
        if hidden.any():
            raise Unfilmable(f"ink marks {np.flatnonzero(hidden).tolist()} cannot be painted "
                             f"where both views see them within {self.max_view_deg} deg near "
                             f"their sites: speaker.mark_view_deg too small for these lips and "
                             f"this rig")
        on_site = self.on_site(marks) > 0.05 * MIN_SITE_OFFSET_MM
        if on_site.any():
            raise Unfilmable(f"ink marks {np.flatnonzero(on_site).tolist()} cannot be kept "
                             f"{MIN_SITE_OFFSET_MM} mm off their marker sites")
        strayed = self.nearer_another_site(marks)
        if strayed.any():
            raise Unfilmable(f"ink marks {np.flatnonzero(strayed).tolist()} could only be "
                             f"painted where both views see them nearer another mark's site "
                             f"than their own, more than {self.min_spacing_mm} mm from "
                             f"their own (to anyone who knows the marker layout, that other "
                             f"mark's): check the rig (rig.azimuth_deg, rig.mirror) and "
                             f"speaker.mark_view_deg")

    def nearer_another_site(self, marks):
        """Whether each mark has strayed to another mark's site, (M,) bool: it lies nearer
        that site than its own, and farther from its own than the spacing rule can push it
        (``min_spacing_mm``). A person paints a mark near its site; where the model's sites
        crowd (the corners) the spacing rule moves a mark toward a neighbour's site, but a
        mark moved along the lip past another site to where both views see it (a corner
        mark carried onto the upper lip) is, in the layout, that other mark's."""
        pts = lip_surface(marks[:, 0], marks[:, 1], self.a)
        dist = np.linalg.norm(pts[:, None] - self.sites[None], axis=2)
        own = dist[np.arange(len(marks)), np.arange(len(marks))]
        return (dist.argmin(axis=1) != np.arange(len(marks))) & (own > self.min_spacing_mm)


def surface_normals(params, a, step=1e-4):
    """Unit outward normals of the rest lips at ``params`` (..., 2), (..., 3): the cross
    product of the surface's derivatives along and across the lip (central differences),
    turned to face out of the face (+z)."""
    params = np.asarray(params, float)
    theta, tau = params[..., 0], params[..., 1]
    d_theta = lip_surface(theta + step, tau, a) - lip_surface(theta - step, tau, a)
    d_tau = lip_surface(theta, tau + step, a) - lip_surface(theta, tau - step, a)
    n = np.cross(d_theta, d_tau)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return n * np.where(n[..., 2:3] < 0, -1.0, 1.0)


def surface_weights(params, a, commissure_mm=3.5):
    """Upper/lower and front/inside weights of surface points for the articulatory model.

    A point moves with the lip it belongs to: the lower lip (``sin theta < 0``) follows the
    jaw, the upper lip does not, whatever its height -- the inner vermilion of the upper lip
    sits below the mouth line's centre when the lips are closed, yet is upper-lip tissue.
    Only around the corners, where the lips join (the commissure, the last
    ``commissure_mm`` of the mouth each side, measured along the mouth), the weight passes
    smoothly from one lip to the other, so that an open mouth narrows to its corners. The
    front of the lips (tau up to the line where they meet) carries the protrusion.

    Parameters
    ----------
    params : (V, 2) ndarray
        ``theta, tau``.
    a : dict
        From ``anatomy`` (the mouth's half width, its asymmetry).
    commissure_mm : float

    Returns
    -------
    lower_weight, front_weight : (V,) ndarray
    """
    c, s = np.cos(params[:, 0]), np.sin(params[:, 0])
    half = a["half_width"] * (1.0 + a["width_asym"] * np.sign(c))
    # Distance from the nearer corner along the mouth, as the mouth line's x measures it.
    from_corner = half * (1.0 - np.abs(c))
    x = np.clip(from_corner / commissure_mm, 0.0, 1.0)
    lower = 0.5 - 0.5 * np.sign(s) * x * x * (3 - 2 * x)
    front = np.clip(1.0 - (params[:, 1] - 0.64) / 0.36, 0.0, 1.0)
    return lower, front
