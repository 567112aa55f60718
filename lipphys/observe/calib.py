"""Calibration of the real camera and its mirror image from a planar target (paper section 3).

Both views of a mirror rig come from one physical camera. The mirror half of a frame is the
real camera's image of the *reflected* target, and a reflected planar target is an ordinary
target with its x coordinates negated. So one ``cv2.calibrateCamera`` over the direct views
(object points P) and the raw mirror views (object points P with x negated) estimates the one
K and distortion from twice the views. The mirror plane then follows from each pose pair:
``R'_i diag(-1, 1, 1) = A R_i`` with ``A = I - 2 n n^T`` and ``t'_i = A t_i + 2 d n``
(camera coordinates); a joint least-squares refinement of the plane and the board poses over
the reprojection error of both views finishes it. The mirror camera is reported as the
*flipped* virtual camera (``lipphys.core.geometry.flipped_virtual_camera``), whose image is
the mirror half flipped left-right.

Command line (also for real photographs)::

    python -m lipphys.observe.calib --rig frame*.png --pattern 9 6 --square 6 --split 640 \
        [--corner-window 5]
    python -m lipphys.observe.calib --left l*.png --right r*.png --pattern 9 6 --square 25
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import least_squares

from lipphys.core.geometry import Camera, Mirror, flip_u, flipped_virtual_camera
from lipphys.core.io import to_builtin
from lipphys.core.video import split_views
from lipphys.observe.corners import board_points, find_corners, physical_order, read_gray

log = logging.getLogger("lipphys")
MIRROR_X = np.diag([-1.0, 1.0, 1.0])


def mirror_from_poses(R_d, t_d, R_m, t_m):
    """The mirror plane ``n . X = d`` (camera coordinates) implied by pose pairs.

    Parameters
    ----------
    R_d, t_d : (P, 3, 3), (P, 3) ndarray
        Board poses seen directly.
    R_m, t_m : (P, 3, 3), (P, 3) ndarray
        Poses of the x-mirrored board seen in the mirror.

    Returns
    -------
    normal : (3,) ndarray
        Unit normal, pointing toward the camera side.
    d : float
    """
    A = np.einsum("pij,jk,plk->pil", R_m, MIRROR_X, R_d).mean(axis=0)
    # I - A = 2 n n^T: the normal is its top eigenvector.
    _, V = np.linalg.eigh(np.eye(3) - 0.5 * (A + A.T))
    n = V[:, -1]
    Apure = np.eye(3) - 2 * np.outer(n, n)
    d = float(np.mean((t_m - t_d @ Apure.T) @ n) / 2)
    if d > 0:  # the camera (origin) is on the reflecting side: n . 0 - d > 0
        n, d = -n, -d
    return n, d


def pack_rig(K, radial, normal, d, poses):
    """The parameter vector of the joint rig refinement.

    Parameters
    ----------
    K : (3, 3) ndarray
    radial : (n_dist,) ndarray
        The radial distortion terms being refined (k1, k2, ...).
    normal : (3,) ndarray
        Mirror normal (camera coordinates); its length is free in the vector.
    d : float
        Mirror offset, ``normal . X = d``.
    poses : (P, 6) ndarray
        Per image: Rodrigues vector and translation of the board (direct view).

    Returns
    -------
    (4 + n_dist + 4 + 6 P,) ndarray
    """
    return np.concatenate([[K[0, 0], K[1, 1], K[0, 2], K[1, 2]], np.ravel(radial),
                           normal, [d], np.ravel(poses)])


def unpack_rig(params, n_dist):
    """Inverse of ``pack_rig``: ``K``, ``dist (5,)`` (unrefined terms 0), the unit mirror
    normal, ``d`` and the flat board poses (6 per image)."""
    fx, fy, cx, cy = params[:4]
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    dist = np.zeros(5)
    dist[:n_dist] = params[4:4 + n_dist]
    normal = params[4 + n_dist:7 + n_dist]
    return K, dist, normal / np.linalg.norm(normal), params[7 + n_dist], params[8 + n_dist:]


def rig_residuals(params, obj, obj_m, direct_pts, mirror_pts, n_dist):
    """Reprojection residuals of both views of every image under one camera and one mirror.

    Each image has one board pose; its mirror view is that pose reflected
    (``R' = A R diag(-1, 1, 1)``, ``t' = A t + 2 d n`` with ``A = I - 2 n n^T``), seen as the
    x-mirrored board ``obj_m``.

    Parameters
    ----------
    params : ndarray
        See ``pack_rig``.
    obj, obj_m : (K, 3) ndarray
        Board points and their x-mirrored copy.
    direct_pts, mirror_pts : list of (K, 2) float32 ndarray
        Detected corners per image (the mirror's in raw frame pixels).
    n_dist : int

    Returns
    -------
    (P * 2 * K * 2,) ndarray
        Per image: the direct view's (u, v) residuals, then the mirror view's.
    """
    K, dist, normal, d, pose = unpack_rig(params, n_dist)
    A = np.eye(3) - 2 * np.outer(normal, normal)
    res = []
    for i in range(len(direct_pts)):
        rv, tv = pose[6 * i:6 * i + 3], pose[6 * i + 3:6 * i + 6]
        p_d, _ = cv2.projectPoints(obj.astype(float), rv, tv, K, dist)
        Rm = A @ cv2.Rodrigues(rv)[0] @ MIRROR_X
        tm = A @ tv + 2 * d * normal
        p_m, _ = cv2.projectPoints(obj_m.astype(float), cv2.Rodrigues(Rm)[0], tm, K, dist)
        res.append(np.concatenate([(p_d.reshape(-1, 2) - direct_pts[i]).ravel(),
                                   (p_m.reshape(-1, 2) - mirror_pts[i]).ravel()]))
    return np.concatenate(res)


def rig_jacobian(params, obj, obj_m, direct_pts, mirror_pts, n_dist):
    """The Jacobian of ``rig_residuals``, analytic, (P * 2 * K * 2, len(params)).

    OpenCV gives the projections' derivatives by the pose, the intrinsics and the distortion
    (``cv2.projectPoints``) and the rotation's by its vector (``cv2.Rodrigues``); the mirror
    view's pose, ``R' = A R M`` and ``t' = A t + 2 d n`` with ``A = I - 2 n n^T``, carries
    them to the board's pose and the mirror plane by the chain rule (``n`` normalized from the
    free vector in ``params``). Each image's rows depend on the shared parameters and on its
    own pose only.

    Parameters and returns as ``rig_residuals``.
    """
    K, dist, normal, d, pose = unpack_rig(params, n_dist)
    raw = params[4 + n_dist:7 + n_dist]
    A = np.eye(3) - 2 * np.outer(normal, normal)
    # d normal / d raw (normalization) and d A / d normal_k.
    dn = (np.eye(3) - np.outer(normal, normal)) / np.linalg.norm(raw)
    dA = [-2 * (np.outer(e, normal) + np.outer(normal, e)) for e in np.eye(3)]
    n_shared = 8 + n_dist
    k2 = 2 * len(obj)
    jac = np.zeros((len(direct_pts) * 2 * k2, len(params)))
    intrinsic = np.r_[6:10, 10:10 + n_dist]  # fx, fy, cx, cy, then the refined radial terms
    for i in range(len(direct_pts)):
        rows = slice(2 * k2 * i, 2 * k2 * i + k2)
        rows_m = slice(2 * k2 * i + k2, 2 * k2 * (i + 1))
        cols = slice(n_shared + 6 * i, n_shared + 6 * i + 6)
        rv, tv = pose[6 * i:6 * i + 3], pose[6 * i + 3:6 * i + 6]
        _, J = cv2.projectPoints(obj.astype(float), rv, tv, K, dist)
        jac[rows, :4 + n_dist] = J[:, intrinsic]
        jac[rows, cols] = J[:, :6]
        R, dR_drv = cv2.Rodrigues(rv)                   # (3, 9): d R.ravel() / d rv
        Rm = A @ R @ MIRROR_X
        tm = A @ tv + 2 * d * normal
        rm, drm_dRm = cv2.Rodrigues(Rm)                 # (9, 3): d rm / d Rm.ravel()
        _, Jm = cv2.projectPoints(obj_m.astype(float), rm, tm, K, dist)
        Jr, Jt = Jm[:, :3], Jm[:, 3:6]
        jac[rows_m, :4 + n_dist] = Jm[:, intrinsic]
        # Row-major vec(A X M) = kron(A, M^T) vec(X).
        drm_drv = drm_dRm.T @ np.kron(A, MIRROR_X.T) @ dR_drv.T
        jac[rows_m, cols] = np.hstack([Jr @ drm_drv, Jt @ A])
        drm_dn = np.column_stack([drm_dRm.T @ (dAk @ R @ MIRROR_X).ravel() for dAk in dA])
        dtm_dn = np.column_stack([dAk @ tv + 2 * d * e for dAk, e in zip(dA, np.eye(3),
                                                                         strict=True)])
        jac[rows_m, 4 + n_dist:7 + n_dist] = (Jr @ drm_dn + Jt @ dtm_dn) @ dn
        jac[rows_m, 7 + n_dist] = Jt @ (2 * normal)
    return jac


def rig_covariance(params, obj, obj_m, direct_pts, mirror_pts, n_dist):
    """The rig's uncertainty at a least-squares solution, from its own residuals alone.

    The Gauss-Newton covariance ``s^2 (J^T J)^+`` (``s^2`` the residuals' variance per
    degree of freedom), the pseudo-inverse dropping the one direction no residual sees (the
    mirror normal's length, ``unpack_rig`` normalizes it). It assumes independent corner
    errors of one spread: what the image noise alone makes of the estimate.

    Parameters as ``rig_residuals``, ``params`` at the solution.

    Returns
    -------
    (len(params), len(params)) ndarray
    """
    J = rig_jacobian(params, obj, obj_m, direct_pts, mirror_pts, n_dist)
    r = rig_residuals(params, obj, obj_m, direct_pts, mirror_pts, n_dist)
    _, S, Vt = np.linalg.svd(J, full_matrices=False)
    seen = S > S[0] * 1e-9
    s2 = float(r @ r) / max(len(r) - int(seen.sum()), 1)
    return s2 * (Vt[seen].T / S[seen] ** 2) @ Vt[seen]


def rig_uncertainty(cov, n_dist):
    """Standard errors of what the rig's users need, from ``rig_covariance``: the mean focal
    length ``focal_se_px``, the principal point's 2 x 2 covariance
    ``principal_point_covariance_px2`` and the baseline ``baseline_se_mm`` (twice the
    mirror's distance from the camera centre)."""
    w = np.array([0.5, 0.5])
    d = 7 + n_dist
    return {"focal_se_px": float(np.sqrt(w @ cov[:2, :2] @ w)),
            "principal_point_covariance_px2": cov[2:4, 2:4],
            "baseline_se_mm": float(2.0 * np.sqrt(cov[d, d]))}


def calibrate_rig(direct_pts, mirror_pts, obj, image_size, refine=True,
                  flags=cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST):
    """Calibrate one camera and a mirror from corners seen directly and in the mirror.

    Parameters
    ----------
    direct_pts : list of (K, 2) ndarray
        Corners in the direct view (frame pixels), one per pose.
    mirror_pts : list of (K, 2) ndarray
        The same corners in the mirror view, in raw frame pixels (not flipped), same order.
    obj : (K, 3) ndarray
        Board object points.
    image_size : (2,) tuple of int
        (width, height).
    refine : bool
        Jointly refine the mirror plane and the board poses.
    flags : int
        ``cv2.calibrateCamera`` flags. The default keeps two radial terms: with a long lens
        (narrow field of view) k3 and the tangential terms are not observable and only trade
        against the focal length and principal point.

    Returns
    -------
    dict
        ``K``, ``dist`` (5,), ``mirror_normal``, ``mirror_d`` (camera coordinates),
        ``rms_direct``, ``rms_mirror`` (px), ``rms_calibrate`` (OpenCV's), the cameras, and
        the estimate's own uncertainty (``rig_uncertainty``) under ``uncertainty``.
    """
    n = len(direct_pts)
    if n < 3 or len(mirror_pts) != n:
        raise ValueError(f"need the target in both views in at least 3 images, got {n}")
    obj = np.asarray(obj, np.float32)
    obj_m = (obj @ MIRROR_X).astype(np.float32)
    objs = [obj] * n + [obj_m] * n
    imgs = [np.asarray(p, np.float32) for p in direct_pts] + \
           [np.asarray(p, np.float32) for p in mirror_pts]
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(objs, imgs, tuple(image_size), None, None,
                                                     flags=flags)
    R = np.array([cv2.Rodrigues(r)[0] for r in rvecs])
    t = np.array([tv.ravel() for tv in tvecs])
    normal, d = mirror_from_poses(R[:n], t[:n], R[n:], t[n:])
    poses = np.concatenate([np.array([cv2.Rodrigues(r)[0].ravel() for r in R[:n]]), t[:n]], 1)

    # Joint refinement of intrinsics, radial distortion, mirror plane and the board poses:
    # the mirror ties each pair of views rigidly (one pose per image, not two), which
    # constrains the focal length far better than independent poses.
    # Refine the radial terms that calibrateCamera was allowed to estimate.
    n_dist = 0 if flags & cv2.CALIB_FIX_K1 else (1 if flags & cv2.CALIB_FIX_K2 else 2)

    x0 = pack_rig(K, dist.ravel()[:n_dist], normal, d, poses)
    args = (obj, obj_m, imgs[:n], imgs[n:], n_dist)
    if refine:
        x0 = least_squares(rig_residuals, x0, jac=rig_jacobian, method="lm", x_scale="jac",
                           args=args).x
    K, dist, normal, d, _ = unpack_rig(x0, n_dist)
    d = float(d)
    r = rig_residuals(x0, *args).reshape(n, 2, -1, 2)
    rms_d = float(np.sqrt((r[:, 0] ** 2).sum(-1).mean()))
    rms_m = float(np.sqrt((r[:, 1] ** 2).sum(-1).mean()))
    W = int(image_size[0])
    cov = rig_covariance(x0, *args)
    rig = 8 + n_dist  # the rig's own parameters, before the board poses
    return {
        "K": K, "dist": dist, "mirror_normal": normal, "mirror_d": d,
        "rms_direct": rms_d, "rms_mirror": rms_m, "rms_calibrate": float(rms),
        "n_images": n, "image_size": [W, int(image_size[1])],
        **rig_cameras(x0[:rig], n_dist, image_size),
        "uncertainty": rig_uncertainty(cov, n_dist),
        "rig": {"params": x0[:rig], "n_dist": n_dist, "covariance": cov[:rig, :rig]},
    }


def rig_cameras(rig_params, n_dist, image_size):
    """The cameras of a rig parameter vector (``pack_rig`` without the board poses), as
    ``cameras.json`` has them: ``direct`` and ``mirror_flipped`` (K, dist, R, t, size) and
    ``baseline_mm``."""
    K, dist, normal, d, _ = unpack_rig(np.asarray(rig_params, float), n_dist)
    real = Camera(K, np.eye(3), np.zeros(3), tuple(int(s) for s in image_size))
    virtual = flipped_virtual_camera(real, Mirror(normal, float(d), np.zeros(3), np.ones(2)))
    dist_flipped = dist.copy()
    dist_flipped[3] = -dist[3]  # p2 changes sign under u -> W - 1 - u
    return {"direct": {**real.to_dict(), "dist": dist.tolist()},
            "mirror_flipped": {**virtual.to_dict(), "dist": dist_flipped.tolist()},
            "baseline_mm": float(np.linalg.norm(virtual.centre - real.centre))}


def detect_rig_corners(paths, pattern, split, window_px=5):
    """Corners in both views of mirror-rig frames (``window_px``: see ``find_corners``).

    Returns
    -------
    direct, mirror : list of (K, 2) ndarray
        Only images where the target is found in both views; mirror corners in raw frame
        pixels, ordered to match the direct ones point for point.
    size : (2,) tuple
    used : list of str
    rejected : list of (str, str)
        The other images, each with the reason.
    """
    direct, mirror, used, rejected, size = [], [], [], [], None
    for path in paths:
        gray = read_gray(path, size)
        size = (gray.shape[1], gray.shape[0])
        d_img, m_img = split_views(gray, split, fill=128)
        pd, pm = find_corners(d_img, pattern, window_px), find_corners(m_img, pattern, window_px)
        if pd is None or pm is None:
            views = [v for v, p in (("direct", pd), ("mirror", pm)) if p is None]
            rejected.append((str(path), f"target not found in the {' and '.join(views)} view"))
            log.info("%s: %s", *rejected[-1])
            continue
        pd = physical_order(pd, d_img, pattern)
        pm_raw = physical_order(pm, m_img, pattern)
        pm_raw = flip_u(pm_raw, gray.shape[1])  # back to raw frame pixels
        direct.append(pd)
        mirror.append(pm_raw)
        used.append(str(path))
    return direct, mirror, size, used, rejected


def calibrate_images(paths, pattern, square, split, window_px=5, min_images=3,
                     max_rms_px=None):
    """Detect and calibrate from mirror-rig images (the ``calibrate`` rule's library call).

    Parameters
    ----------
    paths : sequence of str
    pattern : (2,) tuple of int
    square : float
    split : int
        First column of the direct view.
    window_px : int
        The corner refinement window (see ``find_corners``).
    min_images : int
        Fewest images in which the target must be found in both views.
    max_rms_px : float, optional
        Largest acceptable reprojection RMS in either view.

    Raises
    ------
    ValueError
        If the target is found in both views in fewer than ``min_images`` images (naming the
        images rejected and why), or the reprojection RMS exceeds ``max_rms_px``.
    """
    paths = [str(p) for p in paths]
    if not paths:
        raise ValueError("no calibration images given")
    direct, mirror, size, used, rejected = detect_rig_corners(paths, pattern, split, window_px)
    if len(used) < max(3, min_images):
        why = "; ".join(f"{Path(p).name}: {r}" for p, r in rejected)
        raise ValueError(f"calibration target {tuple(pattern)} found in both views in only "
                         f"{len(used)} of {len(paths)} images under {Path(paths[0]).parent} "
                         f"(need {max(3, min_images)}, calibration.min_images); rejected: "
                         f"{why}. Check calibration.inner_corners and observe.split_column")
    out = calibrate_rig(direct, mirror, board_points(pattern, square), size)
    out["images"] = used
    out["rejected"] = [{"image": p, "reason": r} for p, r in rejected]
    worst = max(out["rms_direct"], out["rms_mirror"])
    if max_rms_px is not None and worst > max_rms_px:
        raise ValueError(f"calibration reprojection RMS {out['rms_direct']:.3f} px (direct), "
                         f"{out['rms_mirror']:.3f} px (mirror) exceeds "
                         f"observe.calibrate.max_rms_px = {max_rms_px}: the corners do not fit "
                         f"one camera and mirror (wrong pattern, or a blurred target)")
    return out


def main(argv=None):
    """The command line (``python -m lipphys.observe.calib`` or ``lipphys-calib``): prints the
    calibration as JSON; exit status 2 with one line on standard error for bad input."""
    from lipphys.observe.stereo import calibrate_stereo, write_opencv_yaml

    def positive(text):
        value = float(text)
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text}")
        return value

    def corners(text):
        value = int(text)
        if value < 3:
            raise argparse.ArgumentTypeError(f"a pattern needs at least 3 inner corners per "
                                             f"row and column, got {text}")
        return value

    parser = argparse.ArgumentParser(prog="lipphys-calib",
                                     description="Calibrate a camera-mirror rig or a stereo "
                                                 "pair from checkerboard images; prints JSON.")
    parser.add_argument("--rig", nargs="+", help="mirror-rig frames (mirror view on the left)")
    parser.add_argument("--split", type=int, help="first column of the direct view (rig mode)")
    parser.add_argument("--left", nargs="+", help="stereo mode: left images")
    parser.add_argument("--right", nargs="+", help="stereo mode: right images, same order")
    parser.add_argument("--pattern", nargs=2, type=corners, required=True,
                        metavar=("NX", "NY"), help="inner corners per row and column")
    parser.add_argument("--square", type=positive, required=True,
                        help="square size (your unit; the translations come out in it)")
    parser.add_argument("--corner-window", type=int, default=5, metavar="PX",
                        help="half-size of the cornerSubPix refinement window (0 = none)")
    parser.add_argument("--max-rms", type=positive, default=1.0, metavar="PX",
                        help="refuse a calibration whose reprojection RMS exceeds this "
                             "(default 1 px)")
    parser.add_argument("--yaml", metavar="PATH",
                        help="stereo mode: also write the result as an OpenCV YAML file")
    parser.add_argument("--verbose", action="store_true",
                        help="log each image's detection to standard error")
    args = parser.parse_args(argv)
    if args.verbose:
        logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
        log.setLevel(logging.INFO)
    try:
        if args.rig:
            if args.split is None:
                parser.error("--rig needs --split")
            res = calibrate_images(args.rig, args.pattern, args.square, args.split,
                                   args.corner_window, max_rms_px=args.max_rms)
        elif args.left and args.right:
            res = calibrate_stereo(args.left, args.right, args.pattern, args.square,
                                   args.corner_window, max_rms_px=args.max_rms)
            if args.yaml:
                write_opencv_yaml(args.yaml, res)
        else:
            parser.error("give --rig FRAMES or --left and --right")
    except (ValueError, cv2.error) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else repr(err)
        print(f"error: {first}", file=sys.stderr)
        return 2
    print(json.dumps(to_builtin(res), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
