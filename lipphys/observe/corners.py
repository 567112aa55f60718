"""Checkerboard corners in an image, found and refined, in one physical order."""

from __future__ import annotations

import cv2
import numpy as np


def board_points(pattern, square):
    """Object points of the inner corners in OpenCV's order, (nx * ny, 3) float32."""
    nx, ny = pattern
    gx, gy = np.meshgrid(np.arange(nx), np.arange(ny))
    return np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)]).astype(np.float32) \
        * np.float32(square)


def detect_grid(gray, pattern):
    """The checkerboard's inner corners, unrefined, by the first detector that finds them.

    ``findChessboardCornersSB`` first, on the image halved in size (a quarter of the pixels:
    3.5 times faster, and found on every rendered rig image; ``find_corners`` refines the
    corners on the full image, to within 1.2e-4 px of where SB's full-size corners refine
    to), then on the full image; then the classic ``findChessboardCorners`` with adaptive
    thresholding, which finds boards SB misses in real photographs (close-ups, strong
    perspective); then the classic detector on the image doubled in size, as OpenCV's own
    stereo sample does.

    Parameters
    ----------
    gray : (H, W) uint8 ndarray
    pattern : (2,) tuple of int

    Returns
    -------
    pts : (nx * ny, 2) float32 ndarray or None
    method : str
        ``"sb x0.5"``, ``"sb"``, ``"classic"``, ``"classic x2"`` or ``"none"``.
    """
    pattern = tuple(int(n) for n in pattern)

    def at_scale(scale):
        if scale == 1:
            return gray
        return cv2.resize(gray, None, fx=scale, fy=scale,
                          interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)

    def full_size(pts, scale):
        # Pixel centres: u_scaled = (u + 0.5) * scale - 0.5.
        return ((pts.reshape(-1, 2) + 0.5) / scale - 0.5).astype(np.float32)

    for scale in (0.5, 1):
        found, pts = cv2.findChessboardCornersSB(at_scale(scale), pattern,
                                                 cv2.CALIB_CB_ACCURACY)
        if found:
            return full_size(pts, scale), "sb" if scale == 1 else f"sb x{scale}"
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    for scale in (1, 2):
        found, pts = cv2.findChessboardCorners(at_scale(scale), pattern, flags)
        if found:
            return full_size(pts, scale), "classic" if scale == 1 else f"classic x{scale}"
    return None, "none"


def find_corners(gray, pattern, window_px=5, return_method=False):
    """Inner corners of a checkerboard, refined to the saddle point.

    ``findChessboardCornersSB`` finds the grid reliably, but its sub-pixel estimates carry a
    bias that grows where squares are small and foreshortened (as in a mirror seen at an
    angle): measured on ideal, area-integrated renders, up to 0.4 px outward at the outermost
    columns, enough to move the focal length by half a percent. ``cv2.cornerSubPix``, which
    solves for the point where the image gradient is orthogonal to every offset in the window,
    is unbiased on a straight-edged corner.

    Parameters
    ----------
    gray : (H, W) uint8 ndarray
    pattern : (2,) tuple of int
    window_px : int
        Half-size of the refinement window; held below 0.4 of the closest corner spacing in
        the image so that one window sees one corner. 0 = no refinement.
    return_method : bool
        Also return which detector found the grid (``detect_grid``).

    Returns
    -------
    (nx * ny, 2) float32 ndarray, or None if the target is not found.
    """
    pts, method = detect_grid(gray, pattern)
    if pts is not None and window_px > 0:
        nx, ny = pattern
        grid = pts.reshape(ny, nx, 2)
        spacing = min(np.linalg.norm(np.diff(grid, axis=0), axis=-1).min(),
                      np.linalg.norm(np.diff(grid, axis=1), axis=-1).min())
        w = int(min(window_px, max(1, int(0.4 * spacing))))
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
        pts = cv2.cornerSubPix(gray, pts.reshape(-1, 1, 2), (w, w), (-1, -1),
                               criteria).reshape(-1, 2)
    return (pts, method) if return_method else pts


def read_gray(path, size=None):
    """A grey image, with a clear error for an unreadable file or (given ``size``, the
    (width, height) of the others) an image of another size."""
    gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if gray is None:
        raise ValueError(f"{path}: cannot read this image")
    if size is not None and (gray.shape[1], gray.shape[0]) != tuple(size):
        raise ValueError(f"{path}: image size {gray.shape[1]}x{gray.shape[0]} differs from "
                         f"the others' {size[0]}x{size[1]}")
    return gray


def physical_order(pts, gray, pattern):
    """Order detected corners the same way in every image and view.

    A detector may return the corners of a checkerboard in either of two orders a half turn
    apart. The board is not symmetric under a half turn when it has an even number of squares
    one way and an odd number the other (as ours): the order kept is the one with a black
    square diagonally before corner 0. The test runs in an image where the board looks
    unmirrored (the direct view, or the flipped mirror view). Corner 0 is then a fixed
    physical corner, though not necessarily the board's own first one: ``findChessboardCornersSB``
    numbers rows down the image, so a board printed with y up is labelled turned over -- a
    proper rigid pose of the same plane, which calibration accepts.

    Parameters
    ----------
    pts : (nx * ny, 2) ndarray
    gray : (H, W) ndarray
    pattern : (2,) tuple of int

    Returns
    -------
    (nx * ny, 2) float32 ndarray
    """
    nx, _ = pattern

    H, W = gray.shape

    def sample(q):
        # A corner's neighbouring square may lie past the image's edge: sample at the edge.
        u = int(np.clip(round(float(q[0])), 0, W - 1))
        v = int(np.clip(round(float(q[1])), 0, H - 1))
        return float(gray[max(v - 1, 0):v + 2, max(u - 1, 0):u + 2].mean())

    p0, ex, ey = pts[0], pts[1] - pts[0], pts[nx] - pts[0]
    before = sample(p0 - 0.5 * ex - 0.5 * ey)
    beside = sample(p0 + 0.5 * ex - 0.5 * ey)
    out = pts if before < beside else pts[::-1]
    return np.ascontiguousarray(out, dtype=np.float32)
