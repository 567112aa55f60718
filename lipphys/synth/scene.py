"""The filming rig: camera and mirror placed from the config, what each view can see, and
where the calibration target is held (paper figures 3 and 4).

The camera and mirror models themselves (``Camera``, ``Mirror``, the flipped virtual
camera) live in ``lipphys.core.geometry``: calibration estimates the same objects.
"""

from __future__ import annotations

import numpy as np

from lipphys.core.geometry import Camera, Mirror, intrinsics, look_at
from lipphys.synth.speaker import euler_to_matrix


def build_rig(cfg):
    """Camera and mirror from the ``rig`` section of the config.

    The camera sits at ``distance_mm`` from ``look_at_mm`` at ``azimuth_deg`` (toward +x) and
    ``elevation_deg``; the vertical mirror passes through ``mirror.point_mm`` with its normal at
    ``mirror.normal_azimuth_deg`` from +x toward +z, and its rectangle is centred
    ``mirror.centre_shift_mm`` from that point along the plane (positive = toward the back).
    The camera then turns toward the midpoint
    of the face and its mirror image, offset by ``aim_offset_deg``, so that the mirror view
    fills the left of the frame and the direct view the right.

    Returns
    -------
    camera : Camera
    mirror : Mirror
    """
    face = np.asarray(cfg["look_at_mm"], dtype=float)
    az, el = np.radians(cfg["azimuth_deg"]), np.radians(cfg["elevation_deg"])
    D = float(cfg["distance_mm"])
    pos = face + D * np.array([np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)])
    m = cfg["mirror"]
    phi = np.radians(m["normal_azimuth_deg"])
    normal = np.array([np.cos(phi), 0.0, np.sin(phi)])
    point = np.asarray(m["point_mm"], dtype=float)
    mirror = Mirror(normal, float(normal @ point), point,
                    np.asarray(m["half_size_mm"], dtype=float))
    # The rectangle's centre slides along the plane, horizontally, by centre_shift_mm.
    h, _ = mirror.axes()
    mirror = Mirror(normal, mirror.d, point + float(m["centre_shift_mm"]) * h,
                    mirror.half_size)
    aim = 0.5 * (face + mirror.reflect(face))
    # Turn the aim about the vertical through the camera by aim_offset_deg.
    off = np.radians(cfg["aim_offset_deg"])
    v = aim - pos
    c, s = np.cos(off), np.sin(off)
    v = np.array([c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]])
    R, t = look_at(pos, pos + v)
    W, H = (int(s) for s in cfg["image_size"])
    K = intrinsics(float(cfg["focal_px"]), (W - 1) / 2.0, (H - 1) / 2.0)
    return Camera(K, R, t, (W, H)), mirror


def mirror_polygon(camera, mirror):
    """The mirror rectangle's outline in the real camera's frame, (4, 2) pixels."""
    uv, _ = camera.project(mirror.corners())
    return uv


def _inside_polygon(uv, poly):
    """Whether points lie inside a convex polygon, (...,) bool."""
    d = np.roll(poly, -1, axis=0) - poly
    rel = uv[..., None, :] - poly
    cross = d[:, 0] * rel[..., 1] - d[:, 1] * rel[..., 0]
    return (cross >= 0).all(-1) | (cross <= 0).all(-1)


def visibility(points, normals, camera, mirror, margin_px=12.0, min_cos=0.1):
    """Geometric visibility of surface points in the direct and the mirror view.

    A point is visible in the direct view when it projects inside the frame, outside the
    mirror's outline, and its surface faces the camera; in the mirror view when the ray
    to its reflection crosses the mirror rectangle, its pixel lies inside the mirror's
    outline, and it faces the virtual camera. (Occlusion by other surfaces is not tested.)

    Parameters
    ----------
    points, normals : (..., 3) ndarray
    camera : Camera
    mirror : Mirror
    margin_px : float
        Required distance from the frame edge.
    min_cos : float
        Minimum cosine between the normal and the direction to the camera.

    Returns
    -------
    (..., 2) bool ndarray
        [..., 0] direct, [..., 1] mirror.
    """
    W, H = camera.size
    poly = mirror_polygon(camera, mirror)

    def in_frame(uv, depth):
        return ((uv[..., 0] > margin_px) & (uv[..., 0] < W - 1 - margin_px)
                & (uv[..., 1] > margin_px) & (uv[..., 1] < H - 1 - margin_px) & (depth > 0))

    def facing(centre):
        to_cam = centre - points
        return ((normals * to_cam).sum(-1)
                > min_cos * np.linalg.norm(to_cam, axis=-1) * np.linalg.norm(normals, axis=-1))

    uv_d, z_d = camera.project(points)
    direct = in_frame(uv_d, z_d) & ~_inside_polygon(uv_d, poly) & facing(camera.centre)
    uv_m, z_m = camera.project(mirror.reflect(points))
    virtual_centre = mirror.reflect(camera.centre)
    seen = (in_frame(uv_m, z_m) & _inside_polygon(uv_m, poly)
            & mirror.hit_inside(camera.centre, points) & facing(virtual_centre))
    return np.stack([direct, seen], axis=-1)


def board_poses(camera, mirror, board_points, n_poses, tilt_deg, shift_mm, centre, rng,
                max_tries=2000):
    """Random calibration-target poses seen whole in both views.

    The board faces the bisector of the directions to the real and the virtual camera, then
    tilts by up to ``tilt_deg`` about two axes, rolls up to ``tilt_deg / 2`` and shifts by up
    to ``shift_mm``; a pose is kept only if the whole printed board (every vertex of its mesh,
    margin included) is visible in both views.

    Parameters
    ----------
    board_points : (K, 3) ndarray
        Board-frame points that must be seen (z = 0).
    centre : (3,) ndarray
        Where the board is held (the face's position).

    Returns
    -------
    (n_poses, 4, 4) ndarray
        Board-to-world transforms.
    """
    centre = np.asarray(centre, float)
    to_real = camera.centre - centre
    to_virt = mirror.reflect(camera.centre) - centre
    facing = to_real / np.linalg.norm(to_real) + to_virt / np.linalg.norm(to_virt)
    # Board axes in world: x as the bisector view's x, z (the printed side's normal) toward
    # the cameras, y = z cross x.
    R0, _ = look_at(centre + facing, centre)
    base = R0.T @ np.diag([1.0, -1.0, -1.0])
    mid = board_points.mean(axis=0)
    poses = []
    for _ in range(max_tries):
        ang = np.radians(rng.uniform(-1, 1, 3) * np.array([tilt_deg, tilt_deg, tilt_deg / 2]))
        R = base @ euler_to_matrix(ang)[0]
        t = centre + rng.uniform(-1, 1, 3) * shift_mm - R @ mid
        world = board_points @ R.T + t
        normal = np.broadcast_to(R[:, 2], world.shape)
        if visibility(world, normal, camera, mirror, margin_px=25.0, min_cos=0.3).all():
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, t
            poses.append(T)
            if len(poses) == n_poses:
                return np.array(poses)
    raise ValueError(f"could only place {len(poses)} of {n_poses} calibration poses seen "
                     f"whole in both views; reduce calibration.tilt_deg/shift_mm or move the "
                     f"mirror")
