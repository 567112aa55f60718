import cv2
import numpy as np
import pytest

from lipphys.core import geometry as scene
from lipphys.model import mesh
from lipphys.synth import render, surfaces
from lipphys.synth import scene as rig


def dark_blob_centroids(image, threshold=110):
    """Centres of dark bluish ink blobs (intensity-weighted), (K, 2).

    The ink is blue-black; the mouth cavity, equally dark, is red-black.
    """
    img = image.astype(float)
    gray = img.mean(axis=2)
    mask = ((gray < threshold) & (img[..., 2] > img[..., 0])).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    out = []
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] < 3 or stats[k, cv2.CC_STAT_AREA] > 400:
            continue
        x0, y0, w, h = stats[k, :4]
        ys = slice(max(y0 - 2, 0), y0 + h + 2)
        xs = slice(max(x0 - 2, 0), x0 + w + 2)
        win = gray[ys, xs]
        wgt = np.clip(threshold + 40 - win, 0, None) * (labels[ys, xs] == k)
        yy, xx = np.mgrid[ys, xs][:, :win.shape[0], :win.shape[1]]
        out.append([(wgt * xx).sum() / wgt.sum(), (wgt * yy).sum() / wgt.sum()])
    return np.array(out)


def expected_pixels(truth, cam, mirror, f):
    pts = np.concatenate([truth["markers"][f], truth["nose"][f][None]])
    direct, _ = cam.project(pts)
    seen, _ = cam.project(mirror.reflect(pts))
    return direct, seen


@pytest.mark.parametrize("frame", [0, 37, 75, 112])
def test_rendered_dots_at_projected_marks(config, lip, setup, frame):
    truth, cam, mirror = setup
    cfg = dict(config["render"], blur_sigma_px=0.0, noise_sigma=0.0)
    img = next(render.render_footage(truth, cam, mirror, cfg, lip.markers, 1, [frame]))
    blobs = dark_blob_centroids(img)
    for view, uv in enumerate(expected_pixels(truth, cam, mirror, frame)):
        for m in range(17):
            if truth["occluded"][frame, m, view]:
                continue
            d = np.linalg.norm(blobs - uv[m], axis=1)
            assert d.min() < 0.5, f"frame {frame} view {view} mark {m}: {d.min():.2f} px off"


def test_occluded_marks_are_hidden(config, lip, setup):
    truth, cam, mirror = setup
    frame = int(np.flatnonzero(truth["occluded"][:, :16, 0].any(axis=1))[0])
    cfg = dict(config["render"], blur_sigma_px=0.0, noise_sigma=0.0)
    img = next(render.render_footage(truth, cam, mirror, cfg, lip.markers, 1, [frame]))
    blobs = dark_blob_centroids(img)
    for view, uv in enumerate(expected_pixels(truth, cam, mirror, frame)):
        for m in np.flatnonzero(truth["occluded"][frame, :, view]):
            assert np.linalg.norm(blobs - uv[m], axis=1).min() > 2.0


def test_frames_deterministic_and_noise_seeded(config, lip, setup):
    truth, cam, mirror = setup
    a = list(render.render_footage(truth, cam, mirror, config["render"], lip.markers, 1, [3, 4]))
    b = list(render.render_footage(truth, cam, mirror, config["render"], lip.markers, 1, [3, 4]))
    c = list(render.render_footage(truth, cam, mirror, config["render"], lip.markers, 2, [3]))
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])
    assert a[0].dtype == np.uint8 and a[0].shape == (720, 1280, 3)


def test_calibration_board_seen_in_both_views(config, setup):
    _, cam, mirror = setup
    c = config["calibration"]
    board = surfaces.checkerboard(c["inner_corners"], c["square_mm"])
    poses = rig.board_poses(cam, mirror, board[0], 3, c["tilt_deg"], c["shift_mm"],
                              config["rig"]["look_at_mm"], np.random.default_rng(0))
    cfg = dict(config["render"], blur_sigma_px=0.0, noise_sigma=0.0)
    images = render.render_calibration(cam, mirror, poses, board, cfg, 1)
    W = cam.size[0]
    split = int(np.ceil(rig.mirror_polygon(cam, mirror)[:, 0].max()))
    for T, img in zip(poses, images, strict=True):
        corners = board[3] @ T[:3, :3].T + T[:3, 3]
        gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
        direct_half = gray.copy()
        direct_half[:, :split] = 128
        found_d, pts_d = cv2.findChessboardCornersSB(direct_half, tuple(c["inner_corners"]))
        assert found_d
        # The mirror half, flipped, shows the board unmirrored.
        mirror_half = gray.copy()
        mirror_half[:, split:] = 128
        flipped = np.ascontiguousarray(mirror_half[:, ::-1])
        found_m, pts_m = cv2.findChessboardCornersSB(flipped, tuple(c["inner_corners"]))
        assert found_m
        direct, _ = cam.project(corners)
        mirrored, _ = cam.project(mirror.reflect(corners))
        for pts, ref in ((pts_d.reshape(-1, 2), direct),
                         (scene.flip_u(pts_m.reshape(-1, 2), W), mirrored)):
            # Corner order may be reversed; compare as sets.
            d = np.linalg.norm(pts[:, None] - ref[None], axis=2).min(axis=0)
            assert np.median(d) < 0.3


def _board_scene(config, setup, n_poses, seed=0):
    _, cam, mirror = setup
    c = config["calibration"]
    board = surfaces.checkerboard(c["inner_corners"], c["square_mm"])
    poses = rig.board_poses(cam, mirror, board[0], n_poses, c["tilt_deg"], c["shift_mm"],
                              config["rig"]["look_at_mm"], np.random.default_rng(seed))
    return cam, mirror, board, poses


def test_a_calibration_image_does_not_depend_on_the_poses_rendered_with_it(config, setup):
    """The calibration images are shared out among workers: a pose rendered alone is the same
    image, noise and all, as that pose rendered among the others (the windows keep the size
    all the poses need; each pose's noise has its own stream)."""
    cam, mirror, board, poses = _board_scene(config, setup, 4, seed=5)
    cfg = dict(config["render"], calibration_supersample=1)
    every = render.render_calibration(cam, mirror, poses, board, cfg, 7)
    alone = render.render_calibration(cam, mirror, poses, board, cfg, 7, which=[2])
    pair = render.render_calibration(cam, mirror, poses, board, cfg, 7, which=[3, 1])
    assert len(alone) == 1 and len(pair) == 2
    np.testing.assert_array_equal(alone[0], every[2])
    np.testing.assert_array_equal(pair[0], every[3])
    np.testing.assert_array_equal(pair[1], every[1])
    assert not np.array_equal(every[1], every[3])


def test_boxed_render_matches_the_whole_frame_render(config, setup):
    """Rendering only boxes of the two views (one sample per pixel) gives the same pixels as
    rendering the whole direct image and the mirror's columns: the box's camera is exact."""
    cam, mirror, board, poses = _board_scene(config, setup, 1)
    pts, faces, colours, _ = board
    world = pts @ poses[0, :3, :3].T + poses[0, :3, 3]
    sizes, boxes = render.board_boxes(cam, mirror, world[None])
    poly = mesh.to_polydata(world, faces)
    poly.cell_data["rgb"] = colours
    actors = [(poly, dict(scalars="rgb", rgb=True, ambient=0.55, diffuse=0.5, specular=0.0))]
    whole = render.TwoViewRenderer(cam, mirror, actors, config["render"])
    boxed = render.TwoViewRenderer(cam, mirror, actors, config["render"], box_sizes=sizes)
    try:
        a, b = whole.render(), boxed.render(boxes[0])
    finally:
        whole.close()
        boxed.close()
    diff = np.abs(a - b).max(axis=-1)
    assert (diff > 2).mean() < 1e-4, f"{(diff > 2).sum()} pixels differ"
    # ... and the boxes hold the whole board: outside them the frame is the bare wall.
    (u, v), (um, vm) = boxes[0]
    (w, h), (wm, hm) = sizes
    W = cam.size[0]
    inside = np.zeros(cam.size[::-1], bool)
    inside[v:v + h, u:u + w] = True
    inside[vm:vm + hm, W - um - wm:W - um] = True
    assert np.abs(a - whole.background).max(axis=-1)[~inside].max() <= 2


# Seeds whose first frame shows every mark in both views (check_footage refuses the others).
@pytest.mark.parametrize("subject, seed", [("model", 3), ("surface", 7)])
def test_boxed_footage_equals_the_whole_frame_footage(config, lip, subject, seed):
    """The clip rendered in boxes around the face over the cached empty frame (blurred once)
    is the clip rendered whole: same frame, blur and noise; only rasterization's float
    rounding may differ."""
    from lipphys.synth.occlusion import filmed_performance

    speaker = dict(config["speaker"], face="anatomical", subject=subject)
    truth = filmed_performance(lip.nodes, lip.markers, speaker, config["rig"], seed)
    cam, mirror = rig.build_rig(config["rig"])
    frames = [0, 71, 140]
    boxed = list(render.render_footage(truth, cam, mirror, config["render"], lip.markers, seed,
                                       frames, boxed=True))
    whole = list(render.render_footage(truth, cam, mirror, config["render"], lip.markers, seed,
                                       frames, boxed=False))
    sizes, _ = render.footage_boxes(truth, surfaces.LipGeometry(truth, lip.markers),
                                    render.SpeakerScene(config["render"], surfaces.LipGeometry(
                                        truth, lip.markers)), cam, mirror)
    assert sizes[1][0] * sizes[1][1] < sizes[0][0] * sizes[0][1]  # the mirror's face is smaller
    for f, a, b in zip(frames, boxed, whole, strict=True):
        diff = np.abs(a.astype(int) - b.astype(int)).max(axis=-1)
        assert (diff > 1).mean() < 1e-4, f"frame {f}: {(diff > 1).sum()} pixels differ"


@pytest.mark.parametrize("supersample", [2, 3])
def test_supersampled_calibration_images_put_corners_at_the_projections(config, setup,
                                                                         supersample):
    """Area-integrated renders: refined corners sit on the true projections without offset
    (a wrong sample grid would shift every corner by (s - 1) / 2s px)."""
    from lipphys.observe import calib

    cam, mirror, board, poses = _board_scene(config, setup, 2, seed=3)
    cfg = dict(config["render"], noise_sigma=0.0, calibration_supersample=supersample)
    images = render.render_calibration(cam, mirror, poses, board, cfg, 1)
    virt = scene.flipped_virtual_camera(cam, mirror)
    split = int(np.ceil(rig.mirror_polygon(cam, mirror)[:, 0].max()))
    errors = []
    for T, img in zip(poses, images, strict=True):
        corners = board[3] @ T[:3, :3].T + T[:3, 3]
        views = calib.split_views(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY), split)
        for gray, camera in zip(views, (cam, virt), strict=True):
            found = calib.find_corners(gray, tuple(config["calibration"]["inner_corners"]))
            assert found is not None
            true = camera.project(corners)[0]
            nearest = np.argmin(np.linalg.norm(found[:, None] - true[None], axis=2), axis=0)
            errors.append(found[nearest] - true)
    err = np.concatenate(errors)
    assert np.abs(err.mean(axis=0)).max() < 0.03
    assert np.sqrt((err ** 2).sum(1).mean()) < 0.08


def test_a_mark_hidden_only_from_the_direct_view_still_shows_in_the_mirror(config, lip):
    # The defect: the renderer drew a teeth-coloured occluder over every mark flagged in the
    # direct view, geometric occlusion included, so a mark seen too obliquely by the direct
    # camera vanished from the mirror too. Only the teeth and the tongue are objects.
    from lipphys.synth.occlusion import filmed_performance

    rig_cfg = dict(config["rig"], grazing_cos=0.35)
    truth = filmed_performance(lip.nodes, lip.markers, config["speaker"], rig_cfg,
                               config["seed"])
    only_direct = (truth["occluded"][:, :16, 0] & ~truth["occluded"][:, :16, 1]
                   & ~truth["mouth_occluded"][:, :16, 0])
    assert only_direct.any(), "grazing_cos 0.35 should hide some marks from the direct view"
    frame, mark = (int(i[0]) for i in np.nonzero(only_direct))
    cam, mirror = rig.build_rig(rig_cfg)
    cfg = dict(config["render"], blur_sigma_px=0.0, noise_sigma=0.0)
    img = next(render.render_footage(truth, cam, mirror, cfg, lip.markers, 1, [frame]))
    _, seen = expected_pixels(truth, cam, mirror, frame)
    d = np.linalg.norm(dark_blob_centroids(img) - seen[mark], axis=1).min()
    assert d < 0.5, f"frame {frame}: mark {mark} missing from the mirror view ({d:.1f} px)"


@pytest.mark.parametrize("s", [1, 2, 3, 4])
def test_pixel_means_are_the_mean_of_each_pixels_supersamples(s):
    rng = np.random.default_rng(s)
    samples = rng.integers(0, 256, (s * 7, s * 9, 3), dtype=np.uint8)
    samples[:s, :s] = 255  # the largest sum the uint16 accumulator must hold
    means = render.pixel_means(samples, s)
    assert means.dtype == np.float32 and means.shape == (7, 9, 3)
    expected = samples.astype(np.float32).reshape(7, s, 9, s, 3).mean(axis=(1, 3),
                                                                       dtype=np.float32)
    np.testing.assert_array_equal(means, expected)
    assert means[0, 0, 0] == 255.0
    # One sample moved by one grey level moves its pixel's mean by 1 / s^2, and only it.
    samples[-1, -1, 2] ^= 1
    changed = render.pixel_means(samples, s) != means
    assert changed.sum() == 1 and changed[-1, -1, 2]


def test_blurring_only_the_changed_boxes_equals_blurring_the_whole_frame():
    """``blur`` with regions (over the blurred background) gives the whole-frame blur
    exactly, including boxes at the image's edges and boxes that overlap."""
    rng = np.random.default_rng(3)
    H, W, sigma = 120, 160, 0.7
    background = np.full((H, W, 3), 90.0, np.float32)
    background[:, 100:] *= 0.9  # an edge in the background (the mirror's outline)
    regions = [(0, 0, 40, 30), (120, 90, 40, 30), (50, 40, 30, 30), (60, 50, 30, 30)]
    image = background.copy()
    for u, v, w, h in regions:
        image[v:v + h, u:u + w] = 255 * rng.random((h, w, 3), dtype=np.float32)
    whole = cv2.GaussianBlur(image, (0, 0), sigma)
    boxed = render.blur(image, sigma, regions, cv2.GaussianBlur(background, (0, 0), sigma))
    np.testing.assert_array_equal(boxed, whole)
    # a region drawn too small is caught: the pixels outside it changed too
    wrong = render.blur(image, sigma, regions[:1], cv2.GaussianBlur(background, (0, 0), sigma))
    assert not np.array_equal(wrong, whole)


def test_unused_occluders_are_parked_beyond_every_view(config, lip, setup):
    """Occluders not in use wait beyond the far plane (clipped, never rasterized) and are
    left out of the scene's extent, so they neither show nor widen the render boxes."""
    truth, cam, mirror = setup
    geometry = surfaces.LipGeometry(truth, lip.markers)
    scene_ = render.SpeakerScene(config["render"], geometry)
    lips = geometry.lips(0)
    occluded = np.zeros(16, bool)
    occluded[3] = True
    scene_.set_pose(lips, truth["head_R"][0], truth["head_t"][0], truth["nose_head"],
                    *geometry.marks(0, lips), occluded)
    pts = np.asarray(scene_.occluders.points).reshape(16, -1, 3)
    far = render.CLIPPING_RANGE_MM[1]
    for view in (cam, scene.flipped_virtual_camera(cam, mirror)):
        depth = view.project(pts)[1]
        assert (depth[~occluded] > far).all()
        assert (depth[occluded] < far).all()
    n_shown = len(render.scene_points(scene_))
    assert n_shown == sum(len(np.asarray(m.points)) for m in (
        scene_.lips, scene_.skin, scene_.nose, scene_.cavity, scene_.dots)) + pts.shape[1]


@pytest.mark.parametrize("face, subject, seed", [("ring", "model", 2),
                                                 ("anatomical", "surface", 7)])
def test_the_mouth_shows_its_dark_inside_only_between_the_lips(config, lip, face, subject, seed,
                                                               monkeypatch):
    """The dark inside of the mouth shows between the lips and nowhere else: wider than a
    rounded mouth it pokes through the cheek beside the corners as a dark spot like an ink
    dot; lower than a wide-open mouth it lets the wall show through the head. These seeds'
    performances round and open the mouth enough for both (and show every mark in the first
    frame, which check_footage requires)."""
    from lipphys.synth.occlusion import filmed_performance

    speaker = dict(config["speaker"], face=face, subject=subject)
    truth = filmed_performance(lip.nodes, lip.markers, speaker, config["rig"], seed)
    cam, mirror = rig.build_rig(config["rig"])
    geo = surfaces.LipGeometry(truth, lip.markers)
    lips_at = [geo.lips(f) for f in range(len(truth["head_R"]))]
    width = [np.ptp(p[geo.border, 0]) for p in lips_at]
    height = [np.ptp(p[:, 1]) for p in lips_at]
    frames = sorted({*np.argsort(width)[:2].tolist(), *np.argsort(height)[-2:].tolist()})
    monkeypatch.setattr(render, "CAVITY_RGB", (0, 255, 0))
    cfg = dict(config["render"], blur_sigma_px=0.0, noise_sigma=0.0)
    for f, img in zip(frames, render.render_footage(truth, cam, mirror, cfg, lip.markers, 1,
                                                    frames), strict=True):
        lips = lips_at[f] @ truth["head_R"][f].T + truth["head_t"][f]
        inside = np.zeros(img.shape[:2], np.uint8)
        for uv in (cam.project(lips)[0], cam.project(mirror.reflect(lips))[0]):
            cv2.fillConvexPoly(inside, cv2.convexHull(uv.astype(np.float32)).astype(np.int32), 1)
        near = cv2.dilate(inside, np.ones((5, 5), np.uint8)) > 0
        core = cv2.erode(inside, np.ones((9, 9), np.uint8)) > 0
        cavity = (img[..., 1] > 150) & (img[..., 0] < 80) & (img[..., 2] < 80)
        assert cavity.any(), f"frame {f}: no cavity pixel at all (the colour check is off)"
        assert not (cavity & ~near).any(), \
            f"frame {f}: {int((cavity & ~near).sum())} cavity pixels beside the lips"
        # The wall is the unlit background colour exactly; inside the lips it is a hole.
        walls = (render.WALL_RGB, np.round(np.float32(cfg["mirror_reflectance"])
                                           * np.array(render.WALL_RGB, np.float32)))
        hole = core & np.any([(img == np.uint8(w)).all(axis=-1) for w in walls], axis=0)
        assert not hole.any(), f"frame {f}: the wall shows through the mouth ({hole.sum()} px)"


def test_sensor_noise_is_standard_normal_and_seeded():
    from scipy import stats

    a = render.sensor_noise(np.random.default_rng(5), (400, 500))
    assert a.dtype == np.float32 and a.shape == (400, 500)
    np.testing.assert_array_equal(a, render.sensor_noise(np.random.default_rng(5), (400, 500)))
    assert not np.array_equal(a, render.sensor_noise(np.random.default_rng(6), (400, 500)))
    assert abs(a.mean()) < 0.01 and abs(a.std() - 1.0) < 0.01
    # Every channel of a colour frame, not only the first (OpenCV's per-channel scalars).
    rgb = render.sensor_noise(np.random.default_rng(5), (300, 400, 3))
    np.testing.assert_allclose(rgb.reshape(-1, 3).std(axis=0), 1.0, atol=0.01)
    assert abs(np.corrcoef(rgb[..., 0].ravel(), rgb[..., 1].ravel())[0, 1]) < 0.01
    # The whole distribution, not only its two moments (a uniform of unit variance fails).
    assert stats.kstest(a.ravel()[:100_000], "norm").pvalue > 0.01
    assert stats.kstest(np.sqrt(12) * (np.random.default_rng(5).random(100_000) - 0.5),
                        "norm").pvalue < 0.01


def test_the_mouth_bag_starts_on_the_lips_inner_edge_and_closes_it():
    """The bag is a disc bounded by the lips' inner edge: its first ring is the edge itself
    and it has no other boundary (V - E + F = 1), so every ray into the opening ends on it."""
    theta = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    edge = np.column_stack([20 * np.cos(theta), 6 * np.sin(theta), np.full(32, -2.0)])
    pts, faces = surfaces.mouth_bag_points(edge), surfaces.mouth_bag_faces(32)
    np.testing.assert_array_equal(pts[:32], edge)
    assert pts[:, 2].max() <= -2.0  # behind the edge, into the head
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    edges, count = np.unique(e, axis=0, return_counts=True)
    assert len(pts) - len(edges) + len(faces) == 1
    boundary = edges[count == 1]
    assert set(map(tuple, boundary)) == {tuple(sorted((k, (k + 1) % 32))) for k in range(32)}


def test_shading_normals_are_vtks_and_turn_with_the_head(config, lip, setup):
    """The normals the scene gives the renderer are VTK's own smooth-shading normals of the
    posed meshes (unit face normals averaged): the nose's, computed once in head coordinates,
    turn with the head."""
    truth, _, _ = setup
    geometry = surfaces.LipGeometry(truth, lip.markers)
    speaker = render.SpeakerScene(config["render"], geometry)
    f = 60
    lips = geometry.lips(f)
    speaker.set_pose(lips, truth["head_R"][f], truth["head_t"][f], truth["nose_head"],
                     *geometry.marks(f, lips), truth["mouth_occluded"][f, :16, 0])
    for part in (speaker.lips, speaker.skin, speaker.nose):
        given = np.asarray(part.point_data["Normals"])
        bare = part.copy()
        bare.point_data.clear()
        vtk_own = np.asarray(bare.compute_normals(cell_normals=False).point_data["Normals"])
        np.testing.assert_allclose(given, vtk_own, atol=1e-5)


def test_posing_without_shading_moves_the_same_vertices(config, lip, setup):
    """The box pass poses the scene without its normals (``shading=False``): every vertex
    lands where the shaded pose puts it, the normals stay as they were, and a pose with a
    new nose mark builds the nose for it."""
    truth, _, _ = setup
    geometry = surfaces.LipGeometry(truth, lip.markers)
    speaker = render.SpeakerScene(config["render"], geometry)
    shaded, bare = [], []
    for f, out, shading in ((40, shaded, True), (80, shaded, True), (40, bare, False)):
        lips = geometry.lips(f)
        speaker.set_pose(lips, truth["head_R"][f], truth["head_t"][f], truth["nose_head"],
                         *geometry.marks(f, lips), truth["mouth_occluded"][f, :16, 0],
                         shading=shading)
        out.append((render.scene_points(speaker),
                    np.asarray(speaker.lips.point_data["Normals"]).copy()))
    np.testing.assert_array_equal(bare[0][0], shaded[0][0])
    np.testing.assert_array_equal(bare[0][1], shaded[1][1])  # frame 80's normals kept
    f = 40
    lips = geometry.lips(f)
    moved = truth["nose_head"] + [0.0, 2.0, 0.0]
    speaker.set_pose(lips, truth["head_R"][f], truth["head_t"][f], moved,
                     *geometry.marks(f, lips), truth["mouth_occluded"][f, :16, 0])
    nose = surfaces.nose_surface(moved)[0] @ truth["head_R"][f].T + truth["head_t"][f]
    np.testing.assert_allclose(np.asarray(speaker.nose.points), nose, atol=1e-9)


def test_the_nose_carries_its_mark_flat_on_its_tip():
    """The nose is one closed surface, as wide across the alae as measured noses (about
    41 mm), standing 18-24 mm out of the face at its tip; the mark is one of its vertices,
    and the dot lies flat on it there."""
    mark = np.array([0.0, 30.0, 20.0])
    points, normals, faces, mark_normal = surfaces.nose_surface(mark)
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    edges, count = np.unique(e, axis=0, return_counts=True)
    assert (count == 2).all() and len(points) - len(edges) + len(faces) == 2  # a closed sphere
    at = np.flatnonzero(np.linalg.norm(points - mark, axis=1) < 1e-9)
    assert len(at) == 1
    np.testing.assert_allclose(mark_normal, normals[at[0]])
    assert mark_normal[2] > 0.5 and abs(mark_normal[0]) < 0.1  # facing forward, on the midline
    assert 37.0 < np.ptp(points[:, 0]) < 46.0
    assert 18.0 < points[:, 2].max() - points[:, 2].min() < 24.0
    # Outward normals everywhere (lit from outside).
    assert (np.einsum("ij,ij->i", normals, points - points.mean(axis=0)) > 0).all()


def test_the_texture_is_fixed_to_the_rest_face(config, lip, setup):
    """The lips' and the skin's texture coordinates are their rest positions' (planar), and
    posing the scene moves the meshes without touching them: the texture moves with the
    skin. Each view gets its own texture (one shared by two windows is re-uploaded at every
    render)."""
    from lipphys.synth.texture import planar_tcoords

    truth, cam, mirror = setup
    geometry = surfaces.LipGeometry(truth, lip.markers)
    speaker = render.SpeakerScene(config["render"], geometry, seed=5)
    rest = geometry.rest_lips()
    rests = {"lips": rest, "skin": geometry.skin(rest)}
    f = 90
    lips = geometry.lips(f)
    speaker.set_pose(lips, truth["head_R"][f], truth["head_t"][f], truth["nose_head"],
                     *geometry.marks(f, lips), truth["mouth_occluded"][f, :16, 0])
    for name, at_rest in rests.items():
        part = getattr(speaker, name)
        assert np.abs(np.asarray(part.points) - at_rest).max() > 1.0  # moved (mm)
        np.testing.assert_allclose(np.asarray(part.active_texture_coordinates),
                                   planar_tcoords(at_rest))
    renderer = render.TwoViewRenderer(cam, mirror, speaker.actors(), config["render"])
    try:
        textures = [list(pl.renderer.actors.values())[0].GetTexture() for pl in
                    renderer.plotters]
        assert textures[0] is not None and textures[1] is not None
        assert textures[0] is not textures[1]
    finally:
        renderer.close()


@pytest.mark.parametrize("samples", [0, 4])
def test_multisampling_is_the_configs_not_pyvistas_default(config, setup, monkeypatch, samples):
    """The rasterizer's anti-aliasing is what the renderer is given, whatever pyvista's theme
    would give (its default 8, or ``$PYVISTA_MULTI_SAMPLES``): the same config gives the same
    images in any environment, and the setting takes effect (a board's edges differ)."""
    import pyvista as pv

    cam, mirror, board, poses = _board_scene(config, setup, 1, seed=3)
    pts, faces, colours, _ = board
    poly = mesh.to_polydata(pts @ poses[0, :3, :3].T + poses[0, :3, 3], faces)
    poly.cell_data["rgb"] = colours
    actors = [(poly, dict(scalars="rgb", rgb=True, ambient=0.55, diffuse=0.5, specular=0.0))]

    def image(theme_samples, cfg_samples):
        monkeypatch.setattr(pv.global_theme, "multi_samples", theme_samples)
        r = render.TwoViewRenderer(cam, mirror, actors, config["render"],
                                   multi_samples=cfg_samples)
        try:
            assert all(pl.render_window.GetMultiSamples() == cfg_samples for pl in r.plotters)
            return r.render()
        finally:
            r.close()

    other = 4 - samples
    np.testing.assert_array_equal(image(2, samples), image(8, samples))
    assert not np.array_equal(image(2, samples), image(2, other))


def test_footage_and_calibration_images_take_their_own_multisampling(config, lip, setup,
                                                                     monkeypatch):
    """``render.footage_multi_samples`` reaches the footage's renderer and
    ``render.calibration_multi_samples`` the calibration images'."""
    truth, cam, mirror = setup
    given = []
    original = render.TwoViewRenderer.__init__

    def spy(self, *args, multi_samples=0, **kwargs):
        given.append(multi_samples)
        original(self, *args, multi_samples=multi_samples, **kwargs)

    monkeypatch.setattr(render.TwoViewRenderer, "__init__", spy)
    cfg = dict(config["render"], footage_multi_samples=2, calibration_multi_samples=8,
               calibration_supersample=1)
    next(render.render_footage(truth, cam, mirror, cfg, lip.markers, 1, [0]))
    _, _, board, poses = _board_scene(config, setup, 1)
    render.render_calibration(cam, mirror, poses, board, cfg, 7)
    assert given == [2, 8]


def test_a_multisampled_pixel_is_the_plain_mean_of_its_samples(config, setup):
    """A pixel that a white shape's edge halves (the edge along its centre: two of the
    rasterizer's four samples on each side) reads the plain mean of the shape and the wall,
    as a sensor integrating light over the pixel would; VTK's own resolve (averaging as
    gamma-2.2 colours) would read it about 20 grey levels brighter."""
    _, cam, mirror = setup
    W, H = cam.size
    renderer = render.TwoViewRenderer(cam, mirror, [], config["render"], multi_samples=4)
    inside_mirror = renderer.mirror_mask[H // 2, :, 0]
    renderer.close()
    # A column with 60 direct-view columns on its left, all outside the mirror's outline.
    clear = np.convolve(~inside_mirror, np.ones(61), "valid") == 61
    u0 = int(np.flatnonzero(clear)[len(np.flatnonzero(clear)) // 2]) + 60
    corners = np.array([[u0, -40.0], [u0, H + 40.0], [u0 - 400.0, H + 40.0],
                        [u0 - 400.0, -40.0]])
    rays = cam.ray(corners)
    depth = 300.0  # mm in front of the camera, along its axis
    quad = cam.centre + rays * (depth / (rays @ cam.R[2]))[:, None]
    poly = mesh.to_polydata(quad, np.array([[0, 1, 2], [0, 2, 3]]))
    renderer = render.TwoViewRenderer(cam, mirror, [(poly, dict(color="white", lighting=False))],
                                      config["render"], multi_samples=4)
    try:
        row = renderer.render()[40:H - 40, u0 - 3:u0 + 4]
    finally:
        renderer.close()
    wall = np.asarray(render.WALL_RGB, float)
    np.testing.assert_array_equal(row[:, :3], 255.0)
    np.testing.assert_array_equal(row[:, 4:], np.broadcast_to(wall, row[:, 4:].shape))
    plain = 0.5 * (255.0 + wall)
    gamma = 255.0 * (0.5 * (1.0 + (wall / 255.0) ** 2.2)) ** (1 / 2.2)
    assert np.all(gamma - plain > 15)
    np.testing.assert_allclose(row[:, 3], np.broadcast_to(plain, row[:, 3].shape), atol=1.0)


def test_a_mesh_fed_straight_to_its_mapper_renders_as_pyvistas_pipeline_does():
    """``feed_mapper`` takes pyvista's algorithms out from between a mesh and its mapper: a
    textured mesh coloured by a point array with normals of its own, and a mesh coloured by
    a cell array, render the same pixels as through ``add_mesh``'s pipeline, before and
    after the meshes move and recolour (what the footage does at every frame)."""
    import pyvista as pv

    rng = np.random.default_rng(5)
    texture = rng.integers(60, 255, (16, 16, 3), dtype=np.uint8)

    def meshes(shift):
        sphere = pv.Sphere(radius=1.0, center=(shift, 0.0, 0.0), theta_resolution=24,
                           phi_resolution=16)
        sphere.active_texture_coordinates = np.c_[sphere.points[:, 0] - shift,
                                                  sphere.points[:, 1]] * 0.5 + 0.5
        sphere.point_data["shade"] = rng.integers(0, 255, (sphere.n_points, 3), dtype=np.uint8)
        sphere.point_data.active_normals = surfaces.vertex_normals(
            np.asarray(sphere.points), sphere.faces.reshape(-1, 4)[:, 1:], area_weighted=False)
        plane = pv.Plane(center=(-shift, 0.0, -1.5), i_resolution=4, j_resolution=4)
        plane.cell_data["rgb"] = rng.integers(0, 255, (plane.n_cells, 3), dtype=np.uint8)
        return sphere, plane

    def plotter(sphere, plane):
        pl = pv.Plotter(off_screen=True, window_size=(160, 120), lighting="none")
        pl.add_light(pv.Light(position=(2, 3, 5), focal_point=(0, 0, 0),
                              light_type="scene light"))
        actors = [pl.add_mesh(sphere, texture=pv.Texture(texture), scalars="shade", rgb=True,
                              smooth_shading=True, specular=0.3),
                  pl.add_mesh(plane, scalars="rgb", rgb=True)]
        pl.camera_position = [(0, 0, 6), (0, 0, 0), (0, 1, 0)]
        return pl, actors

    def pixels(pl):
        pl.render()
        return pl.screenshot(return_img=True).copy()

    sphere, plane = meshes(0.3)
    pl, actors = plotter(sphere, plane)
    try:
        piped = pixels(pl)
        render.feed_mapper(actors[0], sphere, "shade")
        render.feed_mapper(actors[1], plane, "rgb")
        np.testing.assert_array_equal(pixels(pl), piped)
        moved_sphere, moved_plane = meshes(-0.4)
        sphere.points, plane.points = moved_sphere.points, moved_plane.points
        sphere.point_data["shade"] = moved_sphere.point_data["shade"]
        sphere.point_data.active_normals = moved_sphere.point_data["Normals"]
        plane.cell_data["rgb"] = moved_plane.cell_data["rgb"]
        fed = pixels(pl)
    finally:
        pl.close()
    fresh, _ = plotter(moved_sphere, moved_plane)
    try:
        np.testing.assert_array_equal(fed, pixels(fresh))
    finally:
        fresh.close()
    assert np.abs(fed.astype(int) - piped).max() > 50  # the scene did move and recolour
