"""The synthetic ground truth seen as the observation chain sees its data: true pixels, true
points in the camera's frame, and the true lips in model coordinates -- one definition each,
used by the diagnostics, Table 1 and the figures."""

from __future__ import annotations

import numpy as np

from lipphys.core.geometry import Camera
from lipphys.observe.normalize import normalize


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


def true_normalization(truth, scene, initial, normalize_cfg):
    """The normalization of the *true* marks, exactly as the ``normalize`` rule does it to the
    triangulated ones: nose, lip planes, and the fit of the initial model's marker nodes to
    the reference frame.

    This is the one definition of "the truth in model coordinates": the diagnostics, Table 1
    and the figures all go through it. It depends on the initial model only, never on the
    rest state (which is fitted to the data's rest frame, not to the reference frame).

    Parameters
    ----------
    truth, scene : dict
        ``truth.npz`` and ``scene.json``.
    initial : dict
        The initial model (``initial_mesh.npz``).
    normalize_cfg : dict
        The ``observe.normalize`` section of the config.

    Returns
    -------
    dict
        As ``lipphys.observe.normalize.normalize``.
    """
    return normalize(true_points_camera_frame(truth, scene), initial["nodes"][initial["markers"]],
                     initial["upper_outer"], initial["lower_outer"], up=normalize_cfg["up"],
                     reference_frame=normalize_cfg["reference_frame"],
                     completion_max_rank=normalize_cfg["completion_max_rank"])


def true_model_shapes(truth, scene, initial, normalize_cfg, norm=None):
    """The true lips of every frame mapped into model coordinates, (T, N, 3).

    ``true_normalization``'s transform (``norm``, computed here unless given) applied to all
    true nodes.
    """
    cam = Camera.from_dict(scene["camera"])
    if norm is None:
        norm = true_normalization(truth, scene, initial, normalize_cfg)
    nodes = truth["nodes"] @ cam.R.T + cam.t - norm["nose"][:, None]
    local = np.einsum("tij,tnj->tni", norm["head_R"], nodes)
    return ((local - norm["fit_t"]) @ norm["fit_R"]) / norm["fit_scale"]


def true_lip_surfaces(truth, marker_nodes):
    """The true lips of every frame as triangle meshes in world mm: the high-resolution
    surface of the ``surface`` subject, or the rendered ring of the ``model`` subject.

    Returns
    -------
    vertices : (T, V, 3) ndarray
    faces : (F, 3) ndarray of int
    """
    from lipphys.synth.surfaces import LipGeometry

    geo = LipGeometry(truth, marker_nodes)
    head = np.stack([geo.lips(f) for f in range(len(truth["head_R"]))])
    world = np.einsum("tij,tnj->tni", truth["head_R"], head) + truth["head_t"][:, None]
    return world, geo.faces


def model_to_world(nodes, norm, scene):
    """Model-coordinate nodes back into world mm through a normalization (the inverse of
    ``true_model_shapes``' mapping).

    Parameters
    ----------
    nodes : (T, N, 3) ndarray
    norm : dict
        From ``true_normalization`` (its frames ``T`` must match).
    scene : dict
    """
    cam = Camera.from_dict(scene["camera"])
    local = (nodes * norm["fit_scale"]) @ norm["fit_R"].T + norm["fit_t"]
    in_camera = np.einsum("tji,tnj->tni", norm["head_R"], local) + norm["nose"][:, None]
    return (in_camera - cam.t) @ cam.R


def point_to_surface_mm(points, vertices, faces):
    """Mean distance (mm) from points to a triangle surface, frame by frame.

    Parameters
    ----------
    points : (T, N, 3) ndarray
    vertices : (T, V, 3) ndarray
    faces : (F, 3) ndarray of int

    Returns
    -------
    float
        Mean over frames and points: a mesh that lies on the lips but slides along them
        scores near zero here, though not per DOF.
    """
    from lipphys.model.mesh import to_polydata

    dist = []
    for p, v in zip(points, vertices, strict=True):
        _, closest = to_polydata(v, faces).find_closest_cell(p, return_closest_point=True)
        dist.append(np.linalg.norm(closest - p, axis=1))
    return float(np.mean(dist))
