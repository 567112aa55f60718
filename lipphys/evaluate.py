"""Scoring every stage against the synthetic ground truth (the paper could not do this).

Only evaluation, figures, the book and tests import this module: it reads ``truth.npz`` and
``scene.json``.
"""

from __future__ import annotations

import numpy as np

from lipphys.normalize import normalize
from lipphys.scene import Camera
from lipphys.track import CORRECTED, OK, REACQUIRED


def true_track_pixels(truth, scene):
    """True pixel positions of the 17 marks per view, (T, 17, 2, 2) (view 1 flipped)."""
    pts = np.concatenate([truth["markers"], truth["nose"][:, None]], axis=1)
    cam = Camera.from_dict(scene["camera"])
    virt = Camera.from_dict(scene["virtual_camera_flipped"])
    return np.stack([cam.project(pts)[0], virt.project(pts)[0]], axis=2)


def true_points_camera_frame(truth, scene):
    """True marks (16 lips + nose) in the real camera's frame, (T, 17, 3) mm."""
    pts = np.concatenate([truth["markers"], truth["nose"][:, None]], axis=1)
    cam = Camera.from_dict(scene["camera"])
    return pts @ cam.R.T + cam.t


def _angle_deg(R):
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))


def tracking_errors(tracks, truth, scene, max_ok_px=2.0):
    """Tracking error against the true projections, per view.

    Returns
    -------
    dict per view name: ``rms_px``, ``worst_px`` over unoccluded tracked points,
    ``unflagged_over_2px`` (tracked as good but more than ``max_ok_px`` off, occluded marks
    included), ``lost_unoccluded`` (flagged although visible), ``tracked_occluded``.
    """
    true = true_track_pixels(truth, scene)
    err = np.linalg.norm(tracks["uv"] - true, axis=-1)
    good = np.isin(tracks["status"], [OK, REACQUIRED, CORRECTED])
    occ = truth["occluded"]
    out = {}
    for v, name in enumerate(("direct", "mirror")):
        e, g, o = err[:, :, v], good[:, :, v] & np.isfinite(err[:, :, v]), occ[:, :, v]
        sel = g & ~o
        out[name] = {
            "rms_px": float(np.sqrt(np.mean(e[sel] ** 2))) if sel.any() else None,
            "worst_px": float(e[sel].max()) if sel.any() else None,
            "unflagged_over_2px": int((g & (e > max_ok_px)).sum()),
            "lost_unoccluded": int((~g & ~o).sum()),
            "tracked_occluded": int((g & o).sum()),
            "point_frames": int(e.size),
        }
    return out


def calibration_errors(cameras, scene):
    """Estimated cameras against the true ones (the estimate lives in the real camera's
    frame, so relative quantities are compared)."""
    cam = Camera.from_dict(scene["camera"])
    virt = Camera.from_dict(scene["virtual_camera_flipped"])
    K = np.asarray(cameras["K"])
    f_true = cam.K[0, 0]
    R_rel_true = virt.R @ cam.R.T
    R_rel_est = np.asarray(cameras["mirror_flipped"]["R"])
    baseline_true = float(np.linalg.norm(virt.centre - cam.centre))
    return {
        "focal_error_percent": float(100 * (0.5 * (K[0, 0] + K[1, 1]) - f_true) / f_true),
        "principal_point_error_px": float(np.linalg.norm(K[:2, 2] - cam.K[:2, 2])),
        "baseline_true_mm": baseline_true,
        "baseline_error_mm": float(cameras["baseline_mm"] - baseline_true),
        "rotation_error_deg": _angle_deg(R_rel_est.T @ R_rel_true),
        "reprojection_rms_px": {"direct": cameras["rms_direct"],
                                "mirror": cameras["rms_mirror"]},
    }


def observation_diagnostics(truth, scene, tracks, cameras, points, normalized, model,
                            normalize_cfg):
    """Everything ``diagnostics.json`` reports (issue targets in the README)."""
    true_cam = true_points_camera_frame(truth, scene)
    err3d = np.linalg.norm(points["xyz"] - true_cam, axis=-1)
    finite = np.isfinite(err3d)
    marks = model["nodes"][model["markers"]]
    true_norm = normalize(true_cam, marks, model["upper_outer"], model["lower_outer"],
                          up=normalize_cfg["up"],
                          reference_frame=normalize_cfg["reference_frame"])
    d_norm = np.linalg.norm(normalized["markers"] - true_norm["markers"], axis=-1)
    return {
        "tracking": tracking_errors(tracks, truth, scene),
        "calibration": calibration_errors(cameras, scene),
        "triangulation": {
            "rms_error_mm": float(np.sqrt(np.mean(err3d[finite] ** 2))),
            "worst_error_mm": float(err3d[finite].max()),
            "triangulated_fraction": float(finite.mean()),
            "median_gap_mm": float(np.nanmedian(points["gap"])),
        },
        "normalization": {
            "model_fit_rms_mm": float(normalized["fit_rms"]),
            "rms_vs_true_normalization_model_units": float(np.sqrt(np.nanmean(d_norm ** 2))),
        },
    }
