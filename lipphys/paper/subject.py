"""The independent subject as the book shows it (``speaker.subject: surface`` with
``speaker.face: anatomical``), whatever world the configured run films.

The subject is made for the configured seed and speaker exactly as the ``speaker`` and
``render`` rules would make it with those two settings (where the painter refuses that seed,
for the next seed it does not refuse, and the book says so); one frame of its footage is rendered,
and its lips' own surface is drawn beside the model's mesh. ``subject_summary`` measures what
the book quotes (how much finer the true surface is, how far its vertices and ink marks lie
from the model's nodes); ``make_subject`` writes the figure and ``subject.json``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lipphys.core.io import save_json
from lipphys.model import mesh
from lipphys.paper.figures import _plt

#: The world the figure shows.
WORLD = {"subject": "surface", "face": "anatomical"}
#: Seeds tried, from the configured one on, for a subject that can be filmed: the painter
#: refuses some (2 to 4 of seeds 1-10, ``benchmarks/bench_preflight.py``), and a run that
#: films the model's own subject must not fail for the figure's sake; ten refused in a row
#: is something other than a seed's bad luck.
SEED_TRIES = 10


def subject_performance(model_nodes, marker_nodes, speaker_cfg, rig_cfg, seed,
                        tries=SEED_TRIES):
    """The independent subject's performance for the configured speaker, from the configured
    seed on: the first seed whose subject can be filmed (the painter and the filming checks
    of ``lipphys.synth.occlusion.filmed_performance`` refuse the others, saying why:
    ``Unfilmable``). A setting no seed can film (a plain ``ValueError``) is raised at once.

    Returns
    -------
    truth : dict
        As ``filmed_performance``.
    used : int
        The seed it was made for.
    refused : list of (int, str)
        The seeds before it and why each was refused.

    Raises
    ------
    Unfilmable
        Where none of ``tries`` seeds can be filmed, with every refusal.
    """
    from lipphys.synth.occlusion import filmed_performance
    from lipphys.synth.unfilmable import Unfilmable

    refused = []
    for s in range(int(seed), int(seed) + int(tries)):
        try:
            truth = filmed_performance(model_nodes, marker_nodes, dict(speaker_cfg, **WORLD),
                                       rig_cfg, s)
        except Unfilmable as err:
            refused.append((s, str(err)))
            continue
        return truth, s, refused
    raise Unfilmable(f"the independent subject cannot be filmed for seeds {seed}-"
                     f"{int(seed) + int(tries) - 1}: "
                     + "; ".join(f"seed {k}: {why}" for k, why in refused))


def subject_summary(truth, model_nodes, marker_nodes):
    """What the book says of the independent subject.

    Parameters
    ----------
    truth : dict
        From ``subject_performance``.
    model_nodes : (204, 3) ndarray
    marker_nodes : (16,) ndarray of int

    Returns
    -------
    dict
        ``surface_vertices``, ``surface_triangles``, ``model_nodes``, ``model_faces``,
        ``vertices_per_node``; ``nearest_vertex_to_node_mm`` (min over the model's ring
        nodes, placed on the true lips by their parametric coordinates, of the distance to
        the nearest surface vertex: no node sits on a vertex); ``mark_offset_mm`` (min, max
        distance of the ink marks from their marker nodes' sites), all on the rest lips
        (where the marks were painted).
    """
    head = np.asarray(truth["surface_rest_head"])
    ring = np.asarray(truth["rest_head"][:mesh.N_LIP_NODES])
    nearest = np.linalg.norm(ring[:, None] - head[None], axis=2).min(axis=1)
    off = np.linalg.norm(np.asarray(truth["marks_rest_head"]) - ring[marker_nodes], axis=1)
    return {
        "surface_vertices": int(head.shape[0]),
        "surface_triangles": int(len(truth["surface_faces"])),
        "model_nodes": int(len(model_nodes)),
        "model_faces": int(mesh.N_FACES),
        "vertices_per_node": float(head.shape[0] / len(model_nodes)),
        "nearest_vertex_to_node_mm": float(nearest.min()),
        "mark_offset_mm": [float(off.min()), float(off.max())],
    }


def fig_subject(frame, truth, model_nodes, scale_mm, path):
    """The independent subject: a frame of its footage (both views), its lips' own surface
    (front view, the triangles from the outer border to where the lips meet, corners
    included) with the ink marks, and the model's mesh at the subject's
    scale beside it, the same millimetres.

    Parameters
    ----------
    frame : (H, W, 3) uint8 ndarray
    truth : dict
        From ``subject_performance``.
    model_nodes : (204, 3) ndarray
        The model's initial nodes (model units).
    scale_mm : (3,) sequence
        mm per model unit (``speaker.scale_mm``).
    """
    from matplotlib.tri import Triangulation

    from lipphys.synth.surfaces import lip_faces

    plt = _plt()
    fig = plt.figure(figsize=(12, 4.2))
    grid = fig.add_gridspec(1, 3, width_ratios=[1.5, 1, 1])
    ax = fig.add_subplot(grid[0])
    ax.imshow(frame)
    ax.set_title("frame 0 as the rig films it (mirror view left)", fontsize=9)
    ax.axis("off")
    surface = np.asarray(truth["surface_head"][0])
    marks = np.asarray(truth["marks_head"][0])
    model_mm = np.asarray(model_nodes)[:mesh.N_LIP_NODES] * np.asarray(scale_mm, float)
    faces = np.asarray(truth["surface_faces"])
    # The true lips' front: from the outer border to where the lips meet (tau up to 0.75),
    # the corners included, where the marks at the mouth's ends sit.
    outer = (np.asarray(truth["surface_params"])[:, 1][faces] <= 0.75).all(axis=1)
    model_faces = lip_faces()
    panels = [(surface, faces[outer], marks,
               f"the true lips: {len(surface)} vertices, {len(faces)} triangles"),
              (model_mm, model_faces[model_mm[:, 2][model_faces].mean(axis=1)
                                     > np.median(model_mm[:, 2])], None,
               f"the model: {len(model_nodes)} nodes, {mesh.N_FACES} faces (lip ring)")]
    lim = np.abs(np.concatenate([surface, model_mm])[:, :2]).max(axis=0) * 1.08
    for k, (pts, front, dots, title) in enumerate(panels):
        ax = fig.add_subplot(grid[k + 1])
        ax.triplot(Triangulation(pts[:, 0], pts[:, 1], front), lw=0.25, color="#555")
        if dots is not None:
            ax.plot(dots[:, 0], dots[:, 1], "o", ms=4, color="#1f3c88", label="ink marks")
            ax.legend(fontsize=7, loc="lower right")
        ax.set_xlim(-lim[0], lim[0])
        ax.set_ylim(-lim[1], lim[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: The figures of this module: file name -> function.
SUBJECT_FIGURES = {"fig_subject.png": "fig_subject"}


def make_subject(figure_path, summary_path, model_nodes, marker_nodes, speaker_cfg, rig_cfg,
                 render_cfg, seed):
    """Make the subject for the configured speaker and seed (or the first seed after it whose
    subject can be filmed, ``subject_performance``), render its frame 0, and write the
    figure (``fig_subject``) and the summary (``subject_summary``, JSON, with the ``seed``
    it was made for and the seeds ``refused`` before it, each with why)."""
    from lipphys.synth.render import render_footage
    from lipphys.synth.scene import build_rig

    for path in (figure_path, summary_path):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    truth, used, refused = subject_performance(model_nodes, marker_nodes, speaker_cfg, rig_cfg,
                                               seed)
    camera, mirror = build_rig(rig_cfg)
    frame = next(render_footage(truth, camera, mirror, render_cfg, marker_nodes, used, [0]))
    fig_subject(frame, truth, model_nodes, speaker_cfg["scale_mm"], figure_path)
    summary = dict(subject_summary(truth, model_nodes, marker_nodes), seed=used,
                   refused=[{"seed": k, "why": why} for k, why in refused])
    save_json(summary_path, summary)
    return summary
