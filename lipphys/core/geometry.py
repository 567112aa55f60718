"""Pinhole camera, planar mirror and the mirror's virtual camera (paper figures 3 and 4).

A camera maps world points X (mm) to pixels by ``x = K (R X + t)``, pixel (0, 0) at the centre
of the top-left pixel, u to the right, v down. The mirror is the plane ``n . X = d``. What the
real camera sees through the mirror is the world reflected, ``H X = X - 2 (n . X - d) n``:
the pixel of X in the mirror is ``K (R H X + t)`` -- a camera with rotation ``R A``
(``A = I - 2 n n^T``, det -1, left-handed). Flipping the image left-right
(``u -> W - 1 - u``) makes it an ordinary right-handed camera, the *flipped virtual camera*
``K_f = K`` with ``c_x -> W - 1 - c_x``, ``R_f = D R A``, ``t_f = D (R b + t)``, where
``D = diag(-1, 1, 1)`` and ``b = 2 d n``. Whether a segment to a point crosses a surface
(``segments_blocked``) says whether a view sees it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FLIP = np.diag([-1.0, 1.0, 1.0])


@dataclass(frozen=True)
class Camera:
    """Pinhole camera ``x = K (R X + t)``.

    Attributes
    ----------
    K : (3, 3) ndarray
    R : (3, 3) ndarray
        World-to-camera rotation (camera x right, y down, z forward).
    t : (3,) ndarray
    size : (2,) tuple of int
        Image (width, height) in pixels.
    """

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    size: tuple

    @property
    def centre(self):
        """Centre of projection in world coordinates, (3,) ndarray."""
        return -self.R.T @ self.t

    def project(self, X):
        """Project world points.

        Parameters
        ----------
        X : (..., 3) ndarray

        Returns
        -------
        uv : (..., 2) ndarray
            Pixel coordinates.
        depth : (...,) ndarray
            Depth along the optical axis (negative = behind the camera).
        """
        Xc = np.asarray(X, dtype=float) @ self.R.T + self.t
        x = Xc @ self.K.T
        return x[..., :2] / x[..., 2:3], Xc[..., 2]

    def ray(self, uv):
        """Unit ray directions in world coordinates through pixels, (..., 3)."""
        uv = np.asarray(uv, dtype=float)
        h = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1)
        d = np.linalg.solve(self.K, h.reshape(-1, 3).T).T @ self.R
        return (d / np.linalg.norm(d, axis=1, keepdims=True)).reshape(uv.shape[:-1] + (3,))

    def to_dict(self):
        return {"K": self.K.tolist(), "R": self.R.tolist(), "t": self.t.tolist(),
                "size": list(self.size)}

    @classmethod
    def from_dict(cls, d):
        return cls(np.array(d["K"], float), np.array(d["R"], float), np.array(d["t"], float),
                   tuple(int(s) for s in d["size"]))


@dataclass(frozen=True)
class Mirror:
    """Planar mirror ``n . X = d`` with a finite rectangular extent.

    Attributes
    ----------
    normal : (3,) ndarray
        Unit normal, pointing to the reflecting side (toward the face).
    d : float
    centre : (3,) ndarray
        Centre of the rectangle, on the plane.
    half_size : (2,) ndarray
        Half width (horizontal) and half height of the rectangle [mm].
    """

    normal: np.ndarray
    d: float
    centre: np.ndarray
    half_size: np.ndarray

    def reflect(self, X):
        """``H X``: reflection of world points in the mirror plane, (..., 3)."""
        X = np.asarray(X, dtype=float)
        return X - 2.0 * ((X @ self.normal) - self.d)[..., None] * self.normal

    def axes(self):
        """In-plane unit axes (horizontal, vertical) of the rectangle."""
        up = np.array([0.0, 1.0, 0.0])
        h = np.cross(up, self.normal)
        h /= np.linalg.norm(h)
        return h, np.cross(self.normal, h)

    def corners(self):
        """(4, 3) corners of the mirror rectangle."""
        h, v = self.axes()
        sw, sh = self.half_size
        return np.array([self.centre + a * sw * h + b * sh * v
                         for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])

    def hit_inside(self, origin, X):
        """Whether the segment from ``origin`` to the reflection ``H X`` crosses the mirror
        inside its rectangle (so X is really seen in the mirror from ``origin``).

        Parameters
        ----------
        origin : (3,) ndarray
        X : (..., 3) ndarray

        Returns
        -------
        (...,) bool ndarray
        """
        Xr = self.reflect(X)
        o = np.asarray(origin, float)
        denom = (Xr - o) @ self.normal
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (self.d - o @ self.normal) / denom
        p = o + s[..., None] * (Xr - o)
        h, v = self.axes()
        rel = p - self.centre
        inside = (np.abs(rel @ h) <= self.half_size[0]) & (np.abs(rel @ v) <= self.half_size[1])
        return inside & (s > 0) & (s < 1)

    def to_dict(self):
        return {"normal": self.normal.tolist(), "d": float(self.d),
                "centre": self.centre.tolist(), "half_size": self.half_size.tolist()}

    @classmethod
    def from_dict(cls, d):
        return cls(np.array(d["normal"], float), float(d["d"]), np.array(d["centre"], float),
                   np.array(d["half_size"], float))


def look_at(position, target, up=(0.0, 1.0, 0.0)):
    """World-to-camera rotation and translation of a camera at ``position`` facing ``target``.

    Camera axes: x right, y down (image rows), z forward.

    Returns
    -------
    R : (3, 3) ndarray
    t : (3,) ndarray
    """
    position, target, up = (np.asarray(a, dtype=float) for a in (position, target, up))
    z = target - position
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return R, -R @ position


def intrinsics(f_px, cx, cy):
    """Intrinsic matrix with square pixels and no skew."""
    return np.array([[f_px, 0.0, cx], [0.0, f_px, cy], [0.0, 0.0, 1.0]])


def flipped_virtual_camera(camera, mirror):
    """The mirror view, flipped left-right, as an ordinary right-handed camera.

    Parameters
    ----------
    camera : Camera
    mirror : Mirror

    Returns
    -------
    Camera
        Its pixel of X equals ``W - 1 - u`` (same v) of the real camera's pixel of ``H X``.
    """
    n = mirror.normal
    A = np.eye(3) - 2.0 * np.outer(n, n)
    b = 2.0 * mirror.d * n
    K = camera.K.copy()
    K[0, 2] = camera.size[0] - 1 - camera.K[0, 2]
    R = FLIP @ camera.R @ A
    t = FLIP @ (camera.R @ b + camera.t)
    return Camera(K, R, t, camera.size)


def flip_u(uv, width):
    """Map pixel coordinates between the frame and its left-right flip, (..., 2)."""
    uv = np.array(uv, dtype=float, copy=True)
    uv[..., 0] = width - 1 - uv[..., 0]
    return uv


def similarity_fit(source, target):
    """The uniform-scale similarity ``target ~ s R source + t`` in least squares (Umeyama).

    Parameters
    ----------
    source, target : (N, 3) ndarray
        Corresponding points, N >= 3, finite.

    Returns
    -------
    R : (3, 3) ndarray
        A proper rotation.
    s : float
    t : (3,) ndarray
    """
    mean_s, mean_t = source.mean(0), target.mean(0)
    sc, tc = source - mean_s, target - mean_t
    U, S, Vt = np.linalg.svd(tc.T @ sc)
    D = np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))])
    R = U @ D @ Vt
    s = (S * np.diag(D)).sum() / (sc**2).sum()
    return R, s, mean_t - s * mean_s @ R.T


def segments_blocked(origin, targets, triangles, end_gap_mm=0.3):
    """Whether the segment from ``origin`` to each target crosses any triangle.

    Moller-Trumbore, vectorized over targets and triangles. Hits within ``end_gap_mm`` of the
    target are ignored (a surface point is not hidden by its own surface).

    Parameters
    ----------
    origin : (3,) ndarray
    targets : (M, 3) ndarray
    triangles : (F, 3, 3) ndarray

    Returns
    -------
    (M,) bool ndarray
    """
    o = np.asarray(origin, dtype=float)
    d = np.asarray(targets, dtype=float) - o  # (M, 3), segment parameter s in (0, 1)
    length = np.linalg.norm(d, axis=1)
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    e1, e2 = b - a, c - a  # (F, 3)
    tvec = o - a  # (F, 3)
    q = np.cross(tvec, e1)  # (F, 3)
    # The (M, F) products written out per component: the same arithmetic as cross products
    # and 3-term sums over (M, F, 3) arrays, without the large temporaries.
    dx, dy, dz = (d[:, k, None] for k in range(3))
    p0 = dy * e2[:, 2] - dz * e2[:, 1]
    p1 = dz * e2[:, 0] - dx * e2[:, 2]
    p2 = dx * e2[:, 1] - dy * e2[:, 0]
    det = p0 * e1[:, 0] + p1 * e1[:, 1] + p2 * e1[:, 2]
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    u = (p0 * tvec[:, 0] + p1 * tvec[:, 1] + p2 * tvec[:, 2]) * inv
    v = (dx * q[:, 0] + dy * q[:, 1] + dz * q[:, 2]) * inv
    s = (q[:, 0] * e2[:, 0] + q[:, 1] * e2[:, 1] + q[:, 2] * e2[:, 2])[None] * inv
    s_max = 1.0 - end_gap_mm / length[:, None]
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (s > 1e-9) & (s < s_max)
    return hit.any(axis=1)
