"""The independent subject: lips the model does not share (``speaker.subject: surface``)."""

import copy

import numpy as np
import pytest

from lipphys.core.rng import stage_rng
from lipphys.model import mesh
from lipphys.synth import subject
from lipphys.synth.occlusion import filmed_performance
from lipphys.synth.speaker import simulate
from lipphys.synth.surfaces import LipGeometry
from lipphys.synth.unfilmable import Unfilmable


@pytest.fixture(scope="module")
def surface_config(config):
    cfg = copy.deepcopy(config)
    cfg["speaker"]["subject"] = "surface"
    return cfg


@pytest.fixture(scope="module")
def surface_truth(surface_config, lip):
    return filmed_performance(lip.nodes, lip.markers, surface_config["speaker"],
                              surface_config["rig"], surface_config["seed"])


def test_the_surface_is_finer_than_the_model_and_sampled_apart_from_it(surface_truth):
    V = surface_truth["surface_head"].shape[1]
    assert V >= 20 * mesh.N_NODES
    head = surface_truth["surface_head"][0]
    ring = surface_truth["head_nodes"][0, :mesh.N_LIP_NODES]  # the model nodes' points
    d = np.linalg.norm(ring[:, None] - head[None], axis=2).min(axis=1)
    assert d.min() > 0.02, f"a model node lies {d.min():.3f} mm from a surface vertex"
    # ... and the ink marks were painted near the marker sites but on none of them.
    marks = surface_truth["marks_rest_head"]
    site = surface_truth["rest_head"][mesh.build_mesh().markers]
    off = np.linalg.norm(marks - site, axis=1)
    assert (off > 0.9 * subject.MIN_SITE_OFFSET_MM).all() and (off < 4.0).all(), off.round(2)
    assert np.isnan(surface_truth["nodes"][:, mesh.N_LIP_NODES:]).all()  # no true strip


def test_the_anatomy_is_there(surface_config):
    a = subject.anatomy(stage_rng(surface_config["seed"], "speaker"), 1.0)
    x = np.linspace(-12, 12, 241)
    theta = np.arccos(np.clip(x / a["half_width"], -1, 1))  # upper lip
    border = subject.lip_surface(theta, 0.0, a)
    y = border[:, 1]
    peaks = [np.argmax(np.where(x < 0, y, -np.inf)), np.argmax(np.where(x > 0, y, -np.inf))]
    centre = np.argmin(np.abs(x))
    # The cupid's bow: two peaks either side of a dip at the philtrum.
    assert y[centre] < y[peaks[0]] - 0.5 and y[centre] < y[peaks[1]] - 0.5
    assert 3 < abs(x[peaks[0]]) < 9 and 3 < abs(x[peaks[1]]) < 9
    # The tubercle: the upper lip's front stands out at the midline.
    front = subject.lip_surface(theta, 0.45, a)[:, 2]
    assert front[centre] > front[np.argmin(np.abs(x - 10))] + 1.0
    # Asymmetry: the subject is not its own mirror image.
    left = subject.lip_surface(np.pi - 0.3, 0.3, a)
    right = subject.lip_surface(0.3, 0.3, a)
    assert not np.allclose(left * [-1, 1, 1], right, atol=0.05)


def test_the_surface_subject_can_be_filmed_and_its_dots_land_on_the_marks(surface_config, lip):
    from lipphys.synth import render
    from lipphys.synth.scene import build_rig

    truth = filmed_performance(lip.nodes, lip.markers, surface_config["speaker"],
                               surface_config["rig"], surface_config["seed"])
    cam, mirror = build_rig(surface_config["rig"])
    cfg = dict(surface_config["render"], blur_sigma_px=0.0, noise_sigma=0.0)
    img = next(render.render_footage(truth, cam, mirror, cfg, lip.markers, 1, [0]))
    ink = (img.mean(axis=2) < 60) & (img[..., 2] > img[..., 0])  # the blue-black ink
    uv, _ = cam.project(np.concatenate([truth["markers"][0], truth["nose"][:1]]))
    for m, (u, v) in enumerate(uv):
        if truth["occluded"][0, m, 0]:
            continue
        iu, iv = int(round(u)), int(round(v))
        assert ink[iv - 1:iv + 2, iu - 1:iu + 2].any(), f"no ink at mark {m} ({u:.0f}, {v:.0f})"


@pytest.fixture(scope="module")
def view_dirs(config):
    from lipphys.synth.occlusion import rig_view_dirs
    from lipphys.synth.scene import build_rig

    return rig_view_dirs(*build_rig(config["rig"]))


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_the_marks_are_painted_apart_seen_and_near_their_sites(lip, seed, view_dirs):
    rng = stage_rng(seed, "speaker")
    a = subject.anatomy(rng, 1.0)
    site = subject.node_params()[lip.markers]
    jitter = subject.mark_jitter(rng, a, 16)
    unspaced = subject.mark_params(lip.markers, jitter, a, 0.0, view_dirs, 60.0)
    spaced = subject.mark_params(lip.markers, jitter, a, 4.4, view_dirs, 60.0)
    for marks, least in ((spaced, 4.4 * 0.999), (unspaced, 0.0)):
        pts = subject.lip_surface(marks[:, 0], marks[:, 1], a)
        d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
        assert d[np.triu_indices(16, 1)].min() >= least
        assert ((marks[:, 1] >= 0.04 - 1e-9) & (marks[:, 1] <= 0.7 + 1e-9)).all()  # vermilion
        # Both views see every mark within 60 degrees of its normal (half a degree of slack).
        cos = subject.surface_normals(marks, a) @ view_dirs.T
        assert cos.min() >= np.cos(np.radians(60.5)), np.degrees(np.arccos(cos.min(axis=1)))
        off = np.linalg.norm(pts - subject.lip_surface(site[:, 0], site[:, 1], a), axis=1)
        assert off.min() >= 0.95 * subject.MIN_SITE_OFFSET_MM and off.max() < 5.0
    # The spacing rule moves the crowded marks only.
    moved = np.linalg.norm(subject.lip_surface(spaced[:, 0], spaced[:, 1], a)
                           - subject.lip_surface(unspaced[:, 0], unspaced[:, 1], a), axis=1)
    assert np.median(moved) < 0.3 and moved.max() < 5.0, moved.round(2)


def test_the_marks_are_painted_where_the_rig_sees_the_first_frame(surface_config, lip,
                                                                   surface_truth):
    """The painter judges the lips as the take starts (articulation, shape field, head pose
    of frame 0), and that judgement is of the lips the truth films: the painter's own map
    from parameters to frame 0 gives the truth's marks there, and every mark faces both of
    the rig's centres within ``mark_view_deg`` (half a degree of slack) in that frame."""
    from lipphys.synth.occlusion import rig_view_centres
    from lipphys.synth.scene import build_rig
    from lipphys.synth.speaker import (
        SurfaceSubject,
        articulation_track,
        head_motion,
        utterance_schedule,
    )

    sp = surface_config["speaker"]
    t = surface_truth
    rng = stage_rng(surface_config["seed"], "speaker")
    lips = SurfaceSubject(lip.markers, sp, rng)
    # The performance's own draws follow the subject's, as in simulate.
    centres, widths, targets = utterance_schedule(sp["utterance"], sp["n_frames"], sp["fps"],
                                                  sp["token_ms"], sp["variation"], rng)
    art, _ = articulation_track(centres, widths, targets, t["times"], sp["coarticulation"])
    R, tr = head_motion(t["times"], sp["head_rotation_deg"], sp["head_translation_mm"], rng)
    np.testing.assert_allclose(R, t["head_R"], atol=1e-12)
    filmed = lips.filmed(art[0], R[0], tr[0], np.asarray(sp["jaw_pivot_mm"], float),
                         sp["protrusion_mm"])
    np.testing.assert_allclose(filmed(t["mark_params"]), t["markers"][0], atol=1e-9)
    rig_centres = rig_view_centres(*build_rig(surface_config["rig"]))
    views = subject.FilmedViews(filmed, rig_centres, R[0][:, 2])
    cos = views.cosines(t["mark_params"])
    assert cos.min() >= np.cos(np.radians(sp["mark_view_deg"] + 0.5)), \
        np.degrees(np.arccos(cos.min(axis=1))).round(1)
    # The same normals as the truth's marks carry (their two neighbours' cross product).
    n_world = t["mark_normals_head"][0] @ R[0].T
    q = filmed(t["mark_params"])
    to = rig_centres[None] - q[:, None]
    truth_cos = (n_world[:, None] * to).sum(-1) / np.linalg.norm(to, axis=-1)
    np.testing.assert_allclose(cos, truth_cos, atol=2e-3)
    # Nothing of the lips lies between a mark and a view's centre as the take starts, nor
    # in more than half of the rehearsal's frames.
    from lipphys.core.geometry import segments_blocked

    step = SurfaceSubject.REHEARSAL_STEP
    hidden = []
    for f in range(0, len(t["times"]), step):
        world = t["surface_head"][f] @ t["head_R"][f].T + t["head_t"][f]
        tri = world[t["surface_faces"]]
        hidden.append([segments_blocked(c, t["markers"][f], tri)
                       for c in rig_centres])
    hidden = np.array(hidden)
    assert not hidden[0].any(), np.argwhere(hidden[0])
    assert hidden.mean(axis=0).max() <= SurfaceSubject.MAX_HIDDEN_SHARE, hidden.mean(axis=0)


def test_a_mark_the_lips_hide_moves_to_the_nearest_clear_place(lip, view_dirs):
    """``blocked`` stands for the ray test: here every place nearer the border than tau 0.3
    on the upper lip's left half is hidden. The marks there move across the lip to just past
    0.3 (the nearest clear place, not farther), keeping the other rules; no other mark moves."""
    rng = stage_rng(2, "speaker")
    a = subject.anatomy(rng, 1.0)
    jitter = subject.mark_jitter(rng, a, 16)
    free = subject.mark_params(lip.markers, jitter, a, 4.4, view_dirs, 60.0)

    def blocked(params):
        p = np.atleast_2d(params)
        return (np.sin(p[:, 0]) > 0) & (np.cos(p[:, 0]) > 0) & (p[:, 1] < 0.3)

    hidden = blocked(free)
    assert hidden.any() and not hidden.all()
    moved = subject.mark_params(lip.markers, jitter, a, 4.4, view_dirs, 60.0, blocked=blocked)
    assert not blocked(moved).any()
    np.testing.assert_array_equal(moved[~hidden], free[~hidden])
    # No farther than straight across the lip to the first clear row of the search grid.
    unit = np.array([a["half_width"], 10.0])
    across = 10.0 * (0.3 + 0.011 - free[hidden, 1])
    assert (np.linalg.norm((moved[hidden] - free[hidden]) * unit, axis=1) <= across).all()
    pts = subject.lip_surface(moved[:, 0], moved[:, 1], a)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    assert d[np.triu_indices(16, 1)].min() >= 4.4 * 0.999

    def everywhere(params):
        return np.ones(len(np.atleast_2d(params)), bool)

    with pytest.raises(Unfilmable, match=r"ink marks \[.*\] are hidden from a view by the lips"):
        subject.mark_params(lip.markers, jitter, a, 4.4, view_dirs, 60.0, blocked=everywhere)


def test_marks_that_cannot_be_spaced_or_seen_say_which(lip, view_dirs):
    rng = stage_rng(1, "speaker")
    a = subject.anatomy(rng, 1.0)
    jitter = subject.mark_jitter(rng, a, 16)
    with pytest.raises(Unfilmable, match=r"cannot be kept 15.0 mm apart .*marks \d+-\d+"):
        subject.mark_params(lip.markers, jitter, a, 15.0, view_dirs, 60.0)
    # Views 120 degrees apart: no lip faces both within 50 degrees.
    apart = np.array([[np.sin(1.05), 0.0, np.cos(1.05)], [-np.sin(1.05), 0.0, np.cos(1.05)]])
    with pytest.raises(Unfilmable, match=r"ink marks \[.*\] cannot be painted where both views"):
        subject.mark_params(lip.markers, jitter, a, 0.0, apart, 50.0)


def test_a_mark_carried_to_another_marks_site_is_refused_and_a_crowded_one_is_not(lip,
                                                                                  view_dirs):
    """A corner mark moved along the lip onto the upper lip's site (here: painted where mark
    12 is) is, to anyone who reads the marker layout, mark 12's: refused, naming it. Within
    the spacing rule's reach of its own site it is not (there the rule itself moved it)."""
    rng = stage_rng(1, "speaker")
    a = subject.anatomy(rng, 1.0)
    site = subject.node_params()[lip.markers]
    marks = subject.mark_params(lip.markers, subject.mark_jitter(rng, a, 16), a, 4.4,
                                view_dirs, 60.0)
    assert not subject.PaintRules(a, site, 4.4, subject.RestViews(a, view_dirs),
                                  60.0).nearer_another_site(marks).any()
    carried = marks.copy()
    carried[0] = marks[12]
    own = np.linalg.norm(subject.lip_surface(*carried[0], a)
                         - subject.lip_surface(*site[0], a))
    rules = subject.PaintRules(a, site, 0.0, subject.RestViews(a, view_dirs), 60.0)
    np.testing.assert_array_equal(np.flatnonzero(rules.nearer_another_site(carried)), [0])
    with pytest.raises(Unfilmable, match=r"ink marks \[0\] could only be painted .* nearer "
                                         r"another mark's site"):
        rules.check(carried)
    roomy = subject.PaintRules(a, site, own + 0.1, subject.RestViews(a, view_dirs), 60.0)
    assert not roomy.nearer_another_site(carried).any()


def test_the_surface_subject_needs_the_views_its_marks_are_painted_for(surface_config, lip):
    with pytest.raises(ValueError, match="view_centres"):
        simulate(lip.nodes, lip.markers, surface_config["speaker"],
                 stage_rng(surface_config["seed"], "speaker"))


def test_an_open_mouth_narrows_to_its_corners(surface_config):
    """The lips join at the corners over the commissure: with the jaw open, the opening is
    half as high as at the midline no farther than half the commissure from a corner, and
    the lips meet at the corner itself (a rectangular opening, corners split apart, is not a
    mouth)."""
    a = subject.anatomy(stage_rng(surface_config["seed"], "speaker"), 1.0)
    commissure = 3.5
    # The inner edges of the upper and lower lip (tau 1) along the mouth, right side.
    x = np.linspace(0.0, 0.999, 400) * a["half_width"] * (1 + a["width_asym"])
    up_theta = np.arccos(x / (a["half_width"] * (1 + a["width_asym"])))
    params = np.concatenate([np.column_stack([up_theta, np.ones_like(x)]),
                             np.column_stack([-up_theta, np.ones_like(x)])])
    lower, _ = subject.surface_weights(params, a, commissure)
    upper_w, lower_w = lower[:len(x)], lower[len(x):]
    from_corner = x[-1] - x
    # Weights: each lip its own away from the corners, halfway at the corner, in between
    # monotone.
    far = from_corner > commissure + 0.05
    assert np.all(upper_w[far] == 0) and np.all(lower_w[far] == 1)
    assert abs(upper_w[-1] - 0.5) < 0.02 and abs(lower_w[-1] - 0.5) < 0.02
    assert np.all(np.diff(lower_w) <= 1e-12) and np.all(np.diff(upper_w) >= -1e-12)
    # The jaw's drop at the inner edge is the weight difference: half of the midline's
    # within half a commissure of the corner.
    gap = lower_w - upper_w
    assert gap[from_corner < 0.5 * commissure].max() <= 0.5 + 1e-9
    assert gap[from_corner > commissure].min() == 1.0


def test_the_books_subject_is_made_for_the_next_seed_the_painter_does_not_refuse(monkeypatch):
    """A run that films the model's own subject does not fail because the independent
    subject the book shows cannot be painted for its seed: the next seed that can is used,
    and each refusal is kept with its reason; where every seed tried is refused, the error
    names them all. A bad setting, which no seed can film, is raised at once, not tried on
    ten seeds."""
    from lipphys.paper import subject as book_subject
    from lipphys.synth import occlusion

    asked = []

    def filmed(model_nodes, marker_nodes, speaker_cfg, rig_cfg, seed):
        asked.append((seed, speaker_cfg["subject"], speaker_cfg["face"]))
        if speaker_cfg.get("fps", 30) <= 0:
            raise ValueError(f"speaker.fps must be positive, got {speaker_cfg['fps']}")
        if seed in (2, 3):
            raise Unfilmable(f"ink marks [0] could only be painted elsewhere (seed {seed})")
        return {"seed": seed}

    monkeypatch.setattr(occlusion, "filmed_performance", filmed)
    speaker = {"subject": "model", "face": "ring"}
    truth, used, refused = book_subject.subject_performance(None, None, speaker, {}, 2)
    assert truth == {"seed": 4} and used == 4
    assert [k for k, _ in refused] == [2, 3] and "(seed 3)" in refused[1][1]
    assert asked == [(s, "surface", "anatomical") for s in (2, 3, 4)]
    assert book_subject.subject_performance(None, None, speaker, {}, 7)[1:] == (7, [])
    with pytest.raises(Unfilmable, match=r"seeds 2-3: seed 2: .*seed 3: "):
        book_subject.subject_performance(None, None, speaker, {}, 2, tries=2)
    asked.clear()
    with pytest.raises(ValueError, match="fps must be positive") as bad:
        book_subject.subject_performance(None, None, dict(speaker, fps=0), {}, 2)
    assert not isinstance(bad.value, Unfilmable) and len(asked) == 1


def test_grid_barycentric_lands_on_the_surfaces_own_triangles():
    """At a grid vertex's parameters the weights pick that vertex; anywhere, a field linear
    in the grid's indices is reproduced exactly (the weights are the triangles'
    barycentric coordinates), across the seam where the ring closes too."""
    params, faces = subject.surface_grid()
    idx, w = subject.grid_barycentric(params[[0, 40, 3000, len(params) - 1]])
    np.testing.assert_allclose(w.max(axis=1), 1.0)
    np.testing.assert_array_equal(idx[np.arange(4), w.argmax(axis=1)], [0, 40, 3000,
                                                                        len(params) - 1])
    rng = np.random.default_rng(3)
    query = np.column_stack([rng.uniform(0, 2 * np.pi, 500), rng.uniform(0, 1, 500)])
    i, j = np.divmod(np.arange(len(params)), subject.N_TAU)
    field = 2.0 * j + 0.0 * i  # linear across the lip; around it the ring closes
    idx, w = subject.grid_barycentric(query)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    assert (w >= -1e-12).all()
    np.testing.assert_allclose((field[idx] * w).sum(axis=1),
                               2.0 * query[:, 1] * (subject.N_TAU - 1), atol=1e-9)
    # Each point's three vertices are one of the surface's triangles.
    tris = {tuple(sorted(f)) for f in faces.tolist()}
    assert all(tuple(sorted(t)) in tris for t in idx.tolist())


def test_the_ink_lies_on_the_lips_a_dots_width_around_each_mark(surface_config,
                                                                surface_truth, lip):
    """The independent subject's ink dots lie on its lips in every frame (within the grid's
    own sag and the ink's lift; a flat disc in the tangent plane sank up to half a
    millimetre into the lip at the corners on this seed), centred on the marks, and a dot's
    diameter across."""
    import pyvista as pv

    from lipphys.core.marks import N_LIP_MARKS
    from lipphys.synth.render import SpeakerScene
    from lipphys.synth.surfaces import DECAL_LIFT_MM, DECAL_RINGS, DOT_SIDES, LipGeometry

    geometry = LipGeometry(surface_truth, lip.markers)
    render_cfg = surface_config["render"]
    r = 0.5 * render_cfg["dot_diameter_mm"]
    scene = SpeakerScene(render_cfg, geometry, 1)
    n_lip = N_LIP_MARKS * (1 + DECAL_RINGS * DOT_SIDES)
    faces = np.column_stack([np.full(len(geometry.faces), 3), geometry.faces]).ravel()
    for f in (0, 50, 100, 149):
        lips = geometry.lips(f)
        marks, normals = geometry.marks(f, lips)
        scene.set_pose(lips, np.eye(3), np.zeros(3), surface_truth["nose_head"], marks,
                       normals, surface_truth["mouth_occluded"][f, :N_LIP_MARKS, 0])
        ink = np.asarray(scene.dots.points)[:n_lip].reshape(N_LIP_MARKS, -1, 3)
        # A dot's diameter across, its outer ring at the ink's radius from the mark (a little
        # short where the corner's crease folds the lips within a dot's reach; the lift
        # along normals that turn across the dot adds up to twice itself).
        reach = np.linalg.norm(ink[:, -DOT_SIDES:] - ink[:, :1], axis=-1)
        assert (reach <= r + 2 * DECAL_LIFT_MM).all() and (reach >= 0.9 * r).all()
        assert np.median(reach) == pytest.approx(r, abs=DECAL_LIFT_MM)
        # Centred over the mark: off it along its normal only (by the grid's sag), to within
        # 0.02 mm (0.07 px) beside it.
        off = ink[:, 0] - marks
        np.testing.assert_allclose(off - (off * normals).sum(-1, keepdims=True) * normals, 0,
                                   atol=0.02)
        assert np.abs(off).max() < 0.25
        probe = pv.PolyData(np.concatenate([ink.reshape(-1, 3), marks + 0.3 * normals]))
        depth = probe.compute_implicit_distance(pv.PolyData(lips, faces))["implicit_distance"]
        depth = depth[:n_lip] * np.sign(np.median(depth[n_lip:]))  # out of the lips: +
        # On them: lifted off their triangles, never sunk (at the mouth's corners, where the
        # lips fold, a lift along the blended normal runs a hair into the fold).
        assert np.abs(depth).max() < 2 * DECAL_LIFT_MM, f"frame {f}: ink off the lips"
        assert depth.min() > -DECAL_LIFT_MM, f"frame {f}: ink {depth.min():.3f} mm inside"


def test_the_ink_found_for_many_frames_at_once_is_each_frames_own(surface_truth, lip):
    """``LipGeometry.ink`` over a frame axis (how the render places the ink of a worker's
    frames) gives, frame by frame, the very vertices and weights it gives one frame at a
    time; and the frames differ (each frame's lips are its own, not the first's)."""
    geometry = LipGeometry(surface_truth, lip.markers)
    frames = [0, 40, 97, 149]
    lips = np.stack([geometry.lips(f) for f in frames])
    marks = np.stack([geometry.marks(f, lips[k])[0] for k, f in enumerate(frames)])
    idx, w = geometry.ink(lips, marks, 1.0)
    assert idx.shape[:2] == (len(frames), 16) and w.shape == idx.shape
    for k in range(len(frames)):
        one_idx, one_w = geometry.ink(lips[k], marks[k], 1.0)
        np.testing.assert_array_equal(idx[k], one_idx)
        np.testing.assert_array_equal(w[k], one_w)
    placed = (lips[np.arange(len(frames))[:, None, None, None], idx] * w[..., None]).sum(-2)
    assert np.linalg.norm(placed[0] - placed[2], axis=-1).max() > 1.0
