import numpy as np
import pytest

from lipphys.synth.shadows import (
    SAMPLES_PER_CELL,
    SceneShadows,
    light_visibility,
    shadow_shading,
    sunflower_taps,
    surface_samples,
)

CELL, ALPHA = 0.5, np.deg2rad(5.0)  # mm; the light's angular radius


def grid(n, half, z=0.0):
    """An n x n grid of points on the plane at height z, (n*n, 3), and its faces."""
    u = np.linspace(-half, half, n)
    x, y = np.meshgrid(u, u, indexing="ij")
    points = np.column_stack([x.ravel(), y.ravel(), np.full(n * n, z)])
    k = np.arange(n * n).reshape(n, n)[:-1, :-1].ravel()
    faces = np.concatenate([np.stack([k, k + n, k + 1], 1), np.stack([k + 1, k + n, k + n + 1], 1)])
    return points, faces


def plate_over_floor(height, half=10.0):
    """A square plate of side 2 * half at ``height`` above a floor: the floor's points (the
    receivers) and the samples of both surfaces (the occluders)."""
    floor, floor_faces = grid(81, 40.0)
    plate, plate_faces = grid(11, half, height)
    occ = np.concatenate([surface_samples(p, f, CELL / SAMPLES_PER_CELL) @ p
                          for p, f in ((floor, floor_faces), (plate, plate_faces))]).T
    return floor, occ


def test_samples_lie_on_their_triangles_and_cover_them(rng):
    points = rng.normal(scale=5.0, size=(30, 3))
    faces = np.array([rng.choice(30, 3, replace=False) for _ in range(20)])
    S = surface_samples(points, faces, 0.5)
    np.testing.assert_allclose(np.asarray(S.sum(axis=1)).ravel(), 1.0)
    assert (S.data >= -1e-12).all()
    samples = S @ points
    # Any point of any triangle has a sample within the spacing.
    w = rng.dirichlet(np.ones(3), size=(len(faces), 50))
    probes = np.einsum("fkc,fcd->fkd", w, points[faces]).reshape(-1, 3)
    nearest = np.min(np.linalg.norm(probes[:, None] - samples[None], axis=2), axis=1)
    assert nearest.max() <= 0.5


def test_a_long_thin_triangle_gets_rows_not_a_square_grid():
    points = np.array([[0.0, 0, 0], [40.0, 0, 0], [40.0, 1.0, 0]])
    n = surface_samples(points, np.array([[0, 1, 2]]), 0.5).shape[0]
    assert n < 0.1 * (40 / 0.5) ** 2 / 2


def test_the_taps_cover_the_unit_disc_evenly():
    taps = sunflower_taps(64)
    assert np.linalg.norm(taps, axis=1).max() <= 1.0
    np.testing.assert_allclose(taps.mean(axis=0), 0.0, atol=0.05)
    # Half the taps within the radius that holds half the disc's area.
    assert abs((np.linalg.norm(taps, axis=1) < np.sqrt(0.5)).mean() - 0.5) < 0.05


@pytest.mark.parametrize("tilt_deg", [0.0, 30.0])
def test_a_plate_shadows_the_floor_where_its_light_is_hidden_with_a_penumbra(tilt_deg):
    h = 10.0
    floor, occ = plate_over_floor(h)
    toward = np.array([np.sin(np.deg2rad(tilt_deg)), 0.0, np.cos(np.deg2rad(tilt_deg))])
    vis = light_visibility(floor, np.tile([0.0, 0, 1], (len(floor), 1)), occ, toward, CELL,
                           ALPHA, 30.0)
    # The plate's shadow: the plate moved down the light's direction onto the floor.
    shift = h * np.tan(np.deg2rad(tilt_deg))
    inside = np.maximum(np.abs(floor[:, 0] + shift), np.abs(floor[:, 1])) - 10.0  # < 0 in
    half_penumbra = ALPHA * h / np.cos(np.deg2rad(tilt_deg)) ** 2 + 2 * CELL
    assert (vis[inside < -half_penumbra] < 0.05).all()
    assert (vis[inside > half_penumbra] > 0.95).all()
    edge = (np.abs(inside) < 0.6) & (np.abs(floor[:, 1]) < 5.0) & (np.abs(floor[:, 0] + shift) > 5)
    assert edge.any() and 0.2 < vis[edge].mean() < 0.8


def test_the_penumbra_widens_with_the_occluders_height():
    widths = []
    for h in (4.0, 16.0):
        _, occ = plate_over_floor(h)
        x = np.arange(5.0, 15.0, 0.02)  # across the plate's edge at x = 10 mm
        line = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
        v = light_visibility(line, np.tile([0.0, 0, 1], (len(x), 1)), occ,
                             np.array([0.0, 0, 1]), CELL, ALPHA, 30.0)
        widths.append(np.ptp(x[(v > 0.1) & (v < 0.9)]))
    assert widths[1] > 2 * widths[0]


def test_lit_surfaces_do_not_shadow_themselves():
    # A sphere and a sloping plane under a light from the side: every point facing the
    # light sees it whole.
    u, v = np.meshgrid(np.linspace(0.05, np.pi - 0.05, 40), np.linspace(0, 2 * np.pi, 80))
    sphere = 8.0 * np.column_stack([np.sin(u).ravel() * np.cos(v).ravel(),
                                    np.sin(u).ravel() * np.sin(v).ravel(), np.cos(u).ravel()])
    k = np.arange(40 * 80).reshape(80, 40)[:-1, :-1].ravel()
    faces = np.concatenate([np.stack([k, k + 40, k + 1], 1),
                            np.stack([k + 1, k + 40, k + 41], 1)])
    normals = sphere / 8.0
    toward = np.array([0.6, 0.0, 0.8])
    vis = light_visibility(sphere, normals, (surface_samples(sphere, faces, CELL / 2) @ sphere).T,
                           toward, CELL, ALPHA, 30.0)
    facing = normals @ toward
    assert (vis[facing > 0.2] > 0.99).all()
    plane, plane_faces = grid(41, 20.0)
    plane[:, 2] = 0.7 * plane[:, 0]  # a 35 degree slope toward the light's side
    n = np.array([-0.7, 0.0, 1.0]) / np.hypot(0.7, 1.0)
    vis = light_visibility(plane, np.tile(n, (len(plane), 1)),
                           (surface_samples(plane, plane_faces, CELL / 2) @ plane).T, toward, CELL,
                           ALPHA, 30.0)
    assert (vis > 0.99).all()


def test_shading_takes_out_the_diffuse_share_of_the_lights_a_point_cannot_see():
    normals = np.array([[0.0, 0, 1], [0.0, 0, 1], [1.0, 0, 0]])
    toward = np.array([[0.0, 0, 1], [1.0, 0, 0]])
    vis = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    f = shadow_shading(normals, vis, toward, [0.75, 0.45], 0.2, 0.8)
    np.testing.assert_allclose(f, [1.0, 0.2 / (0.2 + 0.8 * 0.75), 0.2 / (0.2 + 0.8 * 0.45)])
    assert (shadow_shading(normals, np.ones((2, 3)), toward, [0.75, 0.45], 0.2, 0.8) == 1).all()


def test_a_scene_is_shadowed_by_its_lights_only_and_a_dark_light_casts_none():
    floor, floor_faces = grid(41, 20.0)
    plate, plate_faces = grid(5, 4.0, 6.0)
    normals = np.tile([0.0, 0, 1], (len(floor), 1))
    below = np.linalg.norm(floor[:, :2], axis=1) < 2.0
    lit = SceneShadows([(floor, floor_faces), (plate, plate_faces)],
                       [([0.0, 0.0, 500.0], 0.8), ([500.0, 0.0, 0.0], 0.0)], 5.0, CELL)
    seen = lit.visibility([floor, plate], floor, normals)
    assert seen.shape == (1, len(floor))
    f = lit.shading(normals, seen, 0.2, 0.8)
    np.testing.assert_allclose(f[below], 0.2 / (0.2 + 0.8 * 0.8), atol=1e-9)
    assert (f[np.linalg.norm(floor[:, :2], axis=1) > 8.0] == 1.0).all()
