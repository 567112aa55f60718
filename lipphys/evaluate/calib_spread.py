"""What the calibration's own uncertainty does to the triangulated marks.

The rig's parameters (camera matrix, radial terms, mirror plane) are uncertain by their
covariance (``cameras.json`` ``rig``, ``lipphys.observe.calib.rig_covariance``); every
triangulated point moves with them, all points together: an error of the calibration moves
and scales the whole reconstruction. Linearized (the points' derivatives in the rig's
parameters, by central differences of the triangulation itself), a draw of the parameters'
error gives every point's error, and many draws the spread of the RMS error that the
calibration alone would put on the points.
"""

from __future__ import annotations

import numpy as np

from lipphys.observe.calib import rig_cameras
from lipphys.observe.triangulate import triangulate_tracks

#: Central-difference step of each rig parameter, in its standard errors.
STEP_IN_SE = 1e-3
#: Draws of the rig's error.
N_DRAWS = 4000
#: Quantiles of the calibration-induced RMS error reported.
QUANTILES = (0.05, 0.5, 0.95)


def triangulation_jacobian(uv, cameras, keep):
    """Derivatives of the triangulated points in the rig's parameters.

    Parameters
    ----------
    uv : (T, P, 2, 2) ndarray
        The tracks (``triangulate_tracks``).
    cameras : dict
        ``cameras.json``, with its ``rig`` (``params``, ``n_dist``, ``covariance``) and
        ``image_size``.
    keep : (T, P) bool ndarray
        The point-frames to differentiate (those triangulated).

    Returns
    -------
    (N, 3, R) ndarray
        mm per unit of each of the R rig parameters, for the N kept point-frames.
    """
    rig = cameras["rig"]
    params = np.asarray(rig["params"], float)
    se = np.sqrt(np.clip(np.diag(np.asarray(rig["covariance"], float)), 0.0, None))
    steps = np.where(se > 0, STEP_IN_SE * se, 1e-9 * np.maximum(np.abs(params), 1.0))
    jac = np.empty((int(keep.sum()), 3, len(params)))
    for j, h in enumerate(steps):
        moved = []
        for sign in (1.0, -1.0):
            p = params.copy()
            p[j] += sign * h
            cams = rig_cameras(p, rig["n_dist"], cameras["image_size"])
            # The geometry alone: no ray pair dropped for its angle or gap.
            moved.append(triangulate_tracks(uv, cams, 0.0)["xyz"][keep])
        jac[:, :, j] = (moved[0] - moved[1]) / (2.0 * h)
    return jac


def calibration_spread(uv, cameras, keep, rng, observed_rms=None, thresholds=(),
                       n_draws=N_DRAWS):
    """The RMS error the calibration's uncertainty alone puts on the triangulated points.

    Parameters
    ----------
    uv, cameras, keep
        As ``triangulation_jacobian``.
    rng : numpy.random.Generator
    observed_rms : float, optional
        An RMS error to place among the draws.
    thresholds : sequence of float
        RMS errors (mm) whose share of draws above is reported.
    n_draws : int

    Returns
    -------
    dict
        ``expected_rms_mm`` (the root of the mean squared error over the draws' law,
        exactly), ``rms_quantiles_mm`` {quantile: mm} over ``n_draws`` draws and, with
        ``observed_rms``, ``observed_quantile`` (the share of draws below it);
        ``share_over_mm`` {threshold: share of draws above it}.
    """
    jac = triangulation_jacobian(uv, cameras, keep)
    cov = np.asarray(cameras["rig"]["covariance"], float)
    # Mean over the points of J_i^T J_i: a draw delta has mean squared error delta' M delta.
    M = np.einsum("nkr,nks->rs", jac, jac) / max(len(jac), 1)
    w, V = np.linalg.eigh(0.5 * (cov + cov.T))
    root = V * np.sqrt(np.clip(w, 0.0, None))  # cov = root root^T
    deltas = rng.standard_normal((n_draws, len(w))) @ root.T
    rms = np.sqrt(np.einsum("dr,rs,ds->d", deltas, M, deltas))
    out = {"expected_rms_mm": float(np.sqrt(np.trace(M @ cov))),
           "rms_quantiles_mm": {f"{q:g}": float(np.quantile(rms, q)) for q in QUANTILES},
           "share_over_mm": {f"{t:g}": float((rms > t).mean()) for t in thresholds}}
    if observed_rms is not None:
        out["observed_quantile"] = float((rms < observed_rms).mean())
    return out
