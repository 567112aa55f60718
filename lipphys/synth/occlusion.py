"""What hides a mark from the rig, and the checks that the rig can film the performance at
all -- pure geometry, no rendering, so that the config preflight can run it at parse time."""

from __future__ import annotations

import numpy as np

from lipphys.core.geometry import segments_blocked
from lipphys.core.rng import stage_rng
from lipphys.synth.scene import build_rig, visibility
from lipphys.synth.speaker import simulate
from lipphys.synth.surfaces import LipGeometry
from lipphys.synth.unfilmable import Unfilmable


def _marks_and_normals(truth, marker_nodes):
    normals = LipGeometry(truth, marker_nodes).world_mark_normals()
    R = truth["head_R"]
    nose_n = np.einsum("tij,j->ti", R, np.array([0.0, -0.35, 1.0]) / np.hypot(0.35, 1.0))
    points = np.concatenate([truth["markers"], truth["nose"][:, None]], axis=1)
    return points, np.concatenate([normals, nose_n[:, None]], axis=1)


def view_occlusion(truth, camera, mirror, marker_nodes, grazing_cos):
    """Marks the rig cannot really see: hidden behind the lips or skin, or seen so obliquely
    (cosine to the view below ``grazing_cos``) that the dot is a sliver.

    Parameters
    ----------
    truth : dict
        From ``lipphys.synth.speaker.simulate``.
    camera, mirror : Camera, Mirror
    marker_nodes : (16,) ndarray of int
    grazing_cos : float

    Returns
    -------
    (T, 17, 2) bool ndarray
    """
    points, normals = _marks_and_normals(truth, marker_nodes)
    geo = LipGeometry(truth, marker_nodes)
    faces = np.concatenate([geo.faces, geo.n_vertices + geo.skin_faces()])
    centres = (camera.centre, mirror.reflect(camera.centre))
    out = np.zeros(points.shape[:2] + (2,), dtype=bool)
    for f in range(len(points)):
        lips = geo.lips(f)
        surf = np.concatenate([lips, geo.skin(lips)])
        surf = surf @ truth["head_R"][f].T + truth["head_t"][f]
        tri = surf[faces]
        for view, centre in enumerate(centres):
            # Seen through the mirror, X is viewed from the reflected centre (same geometry).
            to_cam = centre - points[f]
            cos = (normals[f] * to_cam).sum(1) / (np.linalg.norm(normals[f], axis=1)
                                                 * np.linalg.norm(to_cam, axis=1))
            out[f, :, view] = (cos < grazing_cos) | segments_blocked(centre, points[f], tri)
    return out


def rig_view_dirs(camera, mirror):
    """Unit directions from the mouth (the head's origin, at rest) to the camera's centre and
    to its reflection in the mirror (the mirror view's centre), (2, 3)."""
    centres = rig_view_centres(camera, mirror)
    return centres / np.linalg.norm(centres, axis=1, keepdims=True)


def rig_view_centres(camera, mirror):
    """The rig's two centres of projection, world mm, (2, 3): the camera's and its
    reflection in the mirror (the mirror view's): what a person painting the marks checks
    them against."""
    return np.stack([camera.centre, mirror.reflect(camera.centre)])


def filmed_performance(model_nodes, marker_nodes, speaker_cfg, rig_cfg, seed):
    """The speaker's performance with everything that hides a mark from the rig, checked.

    ``occluded`` combines the teeth and tongue (``mouth_occluded``, from
    ``lipphys.synth.speaker.occlusions``) with what the rig geometry hides
    (``view_occlusion``).

    Returns
    -------
    dict
        As ``lipphys.synth.speaker.simulate``.

    Raises
    ------
    Unfilmable
        From the painter (the independent subject's ink marks) or ``check_footage``, before
        anything is rendered: this seed cannot be filmed.
    ValueError
        A setting no seed can film (an unknown phoneme, ``fps <= 0``).
    """
    camera, mirror = build_rig(rig_cfg)
    truth = simulate(model_nodes, marker_nodes, speaker_cfg, stage_rng(seed, "speaker"),
                     view_centres=rig_view_centres(camera, mirror))
    # The teeth and tongue are objects in the scene (the renderer draws them); what a view
    # cannot see for its geometry is only recorded.
    truth["mouth_occluded"] = truth["occluded"]
    truth["occluded"] = truth["mouth_occluded"] | view_occlusion(truth, camera, mirror,
                                                                 marker_nodes,
                                                                 rig_cfg["grazing_cos"])
    check_footage(truth, camera, mirror, marker_nodes)
    return truth


def check_footage(truth, camera, mirror, marker_nodes):
    """Stop before rendering if the rig cannot film the performance.

    Raises ``Unfilmable`` when a mark (or the nose) leaves a view in any frame -- e.g. a mirror
    that cannot see the face -- or when a mark is hidden (``truth["occluded"]``) in a view in
    the first frame (where the tracker labels the marks) or for the whole clip.

    Parameters
    ----------
    truth : dict
        From ``lipphys.synth.speaker.simulate``.
    camera, mirror : Camera, Mirror
    marker_nodes : (16,) ndarray of int
    """
    points, normals = _marks_and_normals(truth, marker_nodes)
    # Facing is judged by view_occlusion (a mark may turn away for a while); here only whether
    # the rig covers the marks at all: in the frame, and in the mirror's extent.
    vis = visibility(points, normals, camera, mirror, min_cos=-2.0)
    names = ("direct", "mirror")
    for view in range(2):
        lost = ~vis[..., view]
        if lost.any():
            marks = np.flatnonzero(lost.any(axis=0))
            frames = np.flatnonzero(lost.any(axis=1))
            raise Unfilmable(
                f"the {names[view]} view cannot see marks {marks.tolist()} (16 = nose) in "
                f"{len(frames)} frames (first {frames[:5].tolist()}): check rig.mirror, "
                f"rig.azimuth_deg/distance_mm and the head motion amplitudes")
        hidden = truth["occluded"][..., view].all(axis=0)
        if hidden.any():
            raise Unfilmable(
                f"marks {np.flatnonzero(hidden).tolist()} are hidden in the {names[view]} view "
                f"in every frame (speaker.occlusion, or turned away from the view): they "
                f"could never be tracked")
        first = truth["occluded"][0, :, view]
        if first.any():
            raise Unfilmable(
                f"marks {np.flatnonzero(first).tolist()} (16 = nose) are hidden in the first "
                f"frame of the {names[view]} view (turned away from it, behind the lips, or "
                f"under the teeth): the tracker labels the marks in frame 0, so each must be "
                f"seen there")
