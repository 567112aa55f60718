"""Head-pose normalization of the 3D marks into model coordinates (paper section 3).

Per frame: subtract the nose; fit planes to the outer marks of the upper and of the lower lip;
their intersection line is the x axis; y is the global up made orthogonal to x; z = x cross y.
Then once for the whole clip: the rotation, per-axis scales and translation that best map the
model's marker nodes onto the first frame (the paper did this by hand in a GUI), inverted and
applied to every frame.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from lipphys.core.geometry import similarity_fit
from lipphys.core.marks import N_LIP_MARKS, NOSE


def fit_plane(points):
    """Least-squares plane through points (NaN rows ignored).

    Parameters
    ----------
    points : (N, 3) ndarray

    Returns
    -------
    normal : (3,) ndarray
        Unit normal (NaN if fewer than 3 finite points).
    centroid : (3,) ndarray
    """
    p = points[np.isfinite(points).all(axis=1)]
    if len(p) < 3:
        return np.full(3, np.nan), np.full(3, np.nan)
    c = p.mean(axis=0)
    _, _, Vt = np.linalg.svd(p - c)
    return Vt[-1], c


def head_frame(marks, upper, lower, side, up):
    """Rotation into the normalized head frame of one frame (paper figure 6).

    Parameters
    ----------
    marks : (16, 3) ndarray
        Lip marks, nose subtracted.
    upper, lower : (k,) ndarray of int
        Marks on the outer part of the upper and of the lower lip.
    side : (16,) ndarray
        +1 for marks on the +x half of the lips, -1 on the -x half, 0 on the midline: orients
        the x axis (the planes' intersection has no sign of its own).
    up : (3,) ndarray
        Global up direction in the data's frame.

    Returns
    -------
    (3, 3) ndarray
        Rows x, y, z of the normalized frame (NaN if a plane cannot be fitted).
    """
    n_u, _ = fit_plane(marks[upper])
    n_l, _ = fit_plane(marks[lower])
    x = np.cross(n_u, n_l)
    norm = np.linalg.norm(x)
    if not np.isfinite(norm) or norm < 1e-9:
        return np.full((3, 3), np.nan)
    x /= norm
    ok = np.isfinite(marks).all(axis=1)
    pos, neg = ok & (side > 0), ok & (side < 0)
    if not (pos.any() and neg.any()):
        return np.full((3, 3), np.nan)
    if x @ (marks[pos].mean(0) - marks[neg].mean(0)) < 0:
        x = -x
    y = up - (up @ x) * x
    y /= np.linalg.norm(y)
    return np.stack([x, y, np.cross(x, y)])


def fit_similarity_per_axis(model, data):
    """``data ~ R diag(s) model + t``: rotation, per-axis scale, translation (least squares).

    Parameters
    ----------
    model, data : (N, 3) ndarray
        Corresponding points (NaN rows in ``data`` ignored).

    Returns
    -------
    R : (3, 3) ndarray
    s : (3,) ndarray
    t : (3,) ndarray
    rms : float
        Residual RMS distance (data units).
    """
    good = np.isfinite(data).all(axis=1)
    m, d = model[good], data[good]
    if len(m) < 4:
        raise ValueError(f"need at least 4 observed marks to fit the model, have {len(m)}")
    # Start from the uniform-scale similarity, then free the three scales.
    R0, s0, t0 = similarity_fit(m, d)

    def residual(p):
        R = Rotation.from_rotvec(p[:3]).as_matrix()
        return ((m * np.exp(p[3:6])) @ R.T + p[6:] - d).ravel()

    p0 = np.concatenate([Rotation.from_matrix(R0).as_rotvec(), np.full(3, np.log(s0)), t0])
    sol = least_squares(residual, p0, method="lm")
    R = Rotation.from_rotvec(sol.x[:3]).as_matrix()
    rms = float(np.sqrt((sol.fun.reshape(-1, 3) ** 2).sum(1).mean()))
    return R, np.exp(sol.x[3:6]), sol.x[6:], rms


def interpolate_rotations(R, valid):
    """Fill the rotations of invalid frames by spherical interpolation between the nearest
    valid ones (held constant before the first and after the last).

    Parameters
    ----------
    R : (T, 3, 3) ndarray
    valid : (T,) bool ndarray

    Returns
    -------
    (T, 3, 3) ndarray
    """
    from scipy.spatial.transform import Slerp

    idx = np.flatnonzero(valid)
    if len(idx) == 0:
        return R
    if len(idx) == 1:
        return np.broadcast_to(R[idx[0]], R.shape).copy()
    t = np.clip(np.arange(len(R)), idx[0], idx[-1])
    return Slerp(idx, Rotation.from_matrix(R[idx]))(t).as_matrix()


#: Hard-impute iterations of ``complete_low_rank`` at most, and the change (relative to the
#: data's spread) below which it stops.
COMPLETION_ITERATIONS, COMPLETION_TOL = 500, 1e-10
#: Frames of each point held out, in one run, to choose the completion's rank, and the fixed
#: stream the runs' starts are drawn from (the choice is the data's, the same every run).
HELD_OUT_FRAMES, HELD_OUT_SEED = 20, 0


def complete_low_rank(X, rank):
    """Missing entries of a frames-by-coordinates matrix from its best rank-``rank`` fit
    (hard impute: the missing entries start at their column's mean and are replaced by the
    truncated SVD's values, around the column means, until they settle).

    Parameters
    ----------
    X : (T, D) ndarray
        NaN where missing.
    rank : int

    Returns
    -------
    (T, D) ndarray
        ``X`` with its missing entries filled; a column with no entry stays NaN, and the
        measured entries are returned as they are.
    """
    X = np.asarray(X, float)
    miss = ~np.isfinite(X)
    cols = ~miss.all(axis=0)
    out = X.copy()
    if not miss[:, cols].any() or rank <= 0:
        return out
    x, m = X[:, cols], miss[:, cols]
    y = np.where(m, np.nanmean(x, axis=0), x)
    scale = max(float(np.nanstd(x)), 1e-12)
    for _ in range(COMPLETION_ITERATIONS):
        mu = y.mean(axis=0)
        U, S, Vt = np.linalg.svd(y - mu, full_matrices=False)
        fit = (U[:, :rank] * S[:rank]) @ Vt[:rank] + mu
        step = np.abs(fit[m] - y[m]).max()
        y[m] = fit[m]
        if step < COMPLETION_TOL * scale:
            break
    out[:, cols] = y
    return out


def completion_rank(points, max_rank):
    """The rank (1 to ``max_rank``) whose completion best predicts measured points held out
    as the tracker loses them: for each point, a run of ``HELD_OUT_FRAMES`` frames it was
    measured in (its three coordinates together). A rank the data do not support fills
    long holes freely (hard impute is then not unique), so the rank is chosen on holes like
    the data's own, not set.

    Parameters
    ----------
    points : (T, M, 3) ndarray
        NaN where missing.
    max_rank : int

    Returns
    -------
    int
        0 where nothing is missing or nothing can be held out.
    """
    points = np.asarray(points, float)
    T, M, _ = points.shape
    measured = np.isfinite(points).all(axis=-1)
    if measured.all() or max_rank <= 0 or T <= HELD_OUT_FRAMES:
        return 0
    rng = np.random.default_rng(HELD_OUT_SEED)
    held = np.zeros((T, M), bool)
    for m, start in enumerate(rng.integers(0, T - HELD_OUT_FRAMES, M)):
        held[start:start + HELD_OUT_FRAMES, m] = True
    held &= measured
    if not held.any():
        return 0
    trial = np.where(held[..., None], np.nan, points).reshape(T, -1)
    target = points[held]
    errors = [np.nanmean(((complete_low_rank(trial, rank).reshape(T, M, 3)[held] - target)
                          ** 2).sum(axis=-1)) for rank in range(1, int(max_rank) + 1)]
    return 1 + int(np.nanargmin(errors)) if np.isfinite(errors).any() else 0


def normalize(xyz, model_marks, upper, lower, up=(0.0, -1.0, 0.0), reference_frame=0,
              interpolate_pose=True, completion_max_rank=0):
    """Normalize the clip's 3D marks into model coordinates.

    Parameters
    ----------
    xyz : (T, 17, 3) ndarray
        Triangulated marks (16 = nose), NaN where missing.
    model_marks : (16, 3) ndarray
        The model's marker nodes.
    upper, lower : (k,) ndarray of int
    up : (3,) array_like
        Global up in the data's frame (the direct camera's -y).
    reference_frame : int
        Frame the model is fitted to (the paper: the first).
    interpolate_pose : bool
        Where a lip plane cannot be fitted (too few outer marks tracked), take the head frame
        from the neighbouring frames (head motion is slow and smooth) instead of dropping the
        frame; such frames are listed in ``pose_interpolated``.
    completion_max_rank : int
        Fit the lip planes to every outer mark, those missing in a frame filled from the
        clip's low-rank fit of the outer marks' nose-relative coordinates (the head's
        rotation and the lips' main gestures; ``complete_low_rank``, its rank chosen up to
        this by ``completion_rank``); 0 fits them to the marks each frame has. Planes fitted
        to a frame's own subset tilt with it: an outer mark lost in some frames turns those
        frames' head frame, which the modes would then learn as motion of the lips. Only
        the planes use the filled marks; ``markers`` keeps the measured ones.

    Returns
    -------
    dict
        ``markers (T, 16, 3)`` in model coordinates; ``head_R (T, 3, 3)``, ``nose (T, 3)``
        (per-frame normalization); ``fit_R``, ``fit_scale``, ``fit_t`` (model -> normalized
        frame); ``fit_rms`` (normalized units, mm); ``valid (T,)``,
        ``pose_interpolated (T,)``; ``completion_rank`` (0: the planes were fitted to each
        frame's own marks).
    """
    xyz = np.asarray(xyz, float)
    up = np.asarray(up, float)
    T = len(xyz)
    nose = xyz[:, NOSE]
    lips = xyz[:, :N_LIP_MARKS] - nose[:, None]
    side = np.sign(np.round(model_marks[:, 0], 9))
    planes = lips.copy()
    outer = np.unique(np.concatenate([upper, lower]))
    rank = completion_rank(lips[:, outer], completion_max_rank)
    if rank > 0:
        planes[:, outer] = complete_low_rank(lips[:, outer].reshape(T, -1),
                                             rank).reshape(T, len(outer), 3)
    head_R = np.array([head_frame(planes[f], upper, lower, side, up) for f in range(T)])
    has_pose = np.isfinite(head_R).all(axis=(1, 2))
    interpolated = np.zeros(T, dtype=bool)
    if interpolate_pose and has_pose.any() and not has_pose.all():
        head_R = interpolate_rotations(head_R, has_pose)
        interpolated = ~has_pose
    local = np.einsum("tij,tnj->tni", head_R, lips)
    valid = np.isfinite(head_R).all(axis=(1, 2)) & np.isfinite(nose).all(axis=1)
    if not valid[reference_frame] or interpolated[reference_frame]:
        raise ValueError(f"frame {reference_frame} cannot be normalized (nose or lip planes "
                         f"missing); choose another normalize.reference_frame")
    R, s, t, rms = fit_similarity_per_axis(model_marks, local[reference_frame])
    # Inverse: model = diag(1/s) R^T (normalized - t)
    markers = ((local - t) @ R) / s
    markers[~valid] = np.nan
    return {"markers": markers, "head_R": head_R, "nose": nose, "fit_R": R, "fit_scale": s,
            "fit_t": t, "fit_rms": np.float64(rms), "valid": valid,
            "pose_interpolated": interpolated, "completion_rank": np.int64(rank)}
