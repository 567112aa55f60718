"""Soft shadows of the face's own relief: the nose's on the philtrum and the upper lip, a
lip's on the other, the chin's and the cheeks'.

The renderer (VTK, rasterizing) has no shadows of its own that fit the render's budget (its
shadow maps doubled a frame's time and drew dark bands along the face's edges): they are
computed here, per vertex, for each light, by an orthographic shadow map of the face's
surfaces seen from the light (samples of every triangle, ``surface_samples``, the highest per
cell) and percentage-closer soft shadows (``light_visibility``: a light of finite size casts a
penumbra that widens with the distance from the occluder). The fraction of each light a vertex
sees then scales that light's diffuse share of its shading (``shadow_shading``), which the
renderer multiplies into the vertex's colour.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

#: Taps of the soft-shadow filter: a sunflower spiral on the unit disc (even cover, no
#: pattern the eye picks up at the penumbra).
N_TAPS = 16
#: Samples of the occluders' surfaces per shadow-map cell, along each direction: at one, a
#: cell that a triangle's shadow only clips may miss it, which the filter's taps average
#: away (the shading of the surface subject's face within 0.15, 0.001 on average, of two
#: samples a cell's, at a quarter of the samples).
SAMPLES_PER_CELL = 1
#: The face's surfaces bend away from their tangent plane by about this over a filter's
#: reach (mm; lips and face curve with radii of 5 mm and more): a receiver is not shadowed
#: by its own surface within it.
CURVATURE_BIAS_MM = 0.3
#: ``n . l`` below which a receiver is treated as grazing (its tangent plane's slope toward
#: the light is capped): there its diffuse share is small.
MIN_FACING = 0.1


def sunflower_taps(n=N_TAPS):
    """Points evenly covering the unit disc, (n, 2) (Vogel's spiral)."""
    k = np.arange(n) + 0.5
    r = np.sqrt(k / n)
    phi = k * np.pi * (3.0 - np.sqrt(5.0))
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])


def surface_samples(points, faces, spacing_mm):
    """Points on every triangle no farther apart than about ``spacing_mm``, as a sparse
    matrix of barycentric weights: ``samples = S @ points``.

    Each triangle is sampled from the corner opposite its longest edge, along its two other
    edges at their own steps (a long thin triangle gets a few rows, not a square grid of its
    longest edge); triangles of the same steps are sampled together.

    Parameters
    ----------
    points : (V, 3) ndarray
        The mesh at rest (its triangles' sizes set how densely each is sampled).
    faces : (F, 3) ndarray of int
    spacing_mm : float

    Returns
    -------
    (S, V) scipy.sparse.csr_matrix
    """
    points, faces = np.asarray(points, float), np.asarray(faces)
    # Edge k is opposite corner k; the triangle is turned so that corner 0 faces its longest.
    opposite = np.linalg.norm(points[np.roll(faces, -1, axis=1)]
                              - points[np.roll(faces, -2, axis=1)], axis=2)
    turn = np.argmax(opposite, axis=1)
    tri = faces[np.arange(len(faces))[:, None], (turn[:, None] + np.arange(3)) % 3]
    along = [np.linalg.norm(points[tri[:, k]] - points[tri[:, 0]], axis=1) for k in (1, 2)]
    steps = np.stack([np.maximum(np.ceil(a / spacing_mm).astype(int), 1) for a in along], 1)
    rows, cols, vals, start = [], [], [], 0
    for n1, n2 in np.unique(steps, axis=0):
        i, j = np.nonzero(np.add.outer(np.arange(n1 + 1) / n1, np.arange(n2 + 1) / n2)
                          <= 1.0 + 1e-9)
        a, b = i / n1, j / n2
        weights = np.column_stack([1.0 - a - b, a, b])  # (m, 3)
        these = tri[(steps == (n1, n2)).all(axis=1)]  # (k, 3)
        m, k = len(weights), len(these)
        rows.append(start + np.repeat(np.arange(k * m), 3))
        cols.append(np.repeat(these, m, axis=0).reshape(-1))
        vals.append(np.tile(weights, (k, 1)).reshape(-1))
        start += k * m
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(start, len(points)))


def light_frame(toward_light):
    """Two unit vectors across the light's direction and the direction, (3, 3) rows."""
    lz = np.asarray(toward_light, float) / np.linalg.norm(toward_light)
    helper = np.array([0.0, 1.0, 0.0]) if abs(lz[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    lx = np.cross(helper, lz)
    lx /= np.linalg.norm(lx)
    return np.stack([lx, np.cross(lz, lx), lz])


def rotate_rows(rotation, rows):
    """``rotation @ rows`` for (3, 3) and (3, N), summed row by row: no BLAS call, whose
    threads, in each of the render's worker processes, would contend for the cores (the
    surface subject's clip took 15.5 s instead of 10 on two workers).

    Returns
    -------
    (3, N) ndarray
    """
    r = np.asarray(rotation, float)
    return np.stack([r[i, 0] * rows[0] + r[i, 1] * rows[1] + r[i, 2] * rows[2]
                     for i in range(3)])


def light_visibility(receivers, normals, occluders, toward_light, cell_mm, light_radius_rad,
                     max_blocker_mm):
    """The fraction of a light each receiver sees past the occluders.

    The occluders' samples, seen along the light's direction, make a height map (the
    highest per cell: what the light reaches first). A receiver is shadowed at a tap of the
    filter where the map stands above its tangent plane there (the plane, not its own
    height: a sloping surface does not shadow itself). The penumbra is as wide as the light
    looks from the receiver times the distance to what blocks it (percentage-closer soft
    shadows): the blockers' mean height above the plane, found over the widest penumbra,
    sets the filter's radius.

    Parameters
    ----------
    receivers : (N, 3) ndarray
        Points to shade (mm).
    normals : (N, 3) ndarray
        Their unit normals.
    occluders : (3, S) ndarray
        Samples of every surface that can cast a shadow (``surface_samples``), spaced at
        most ``cell_mm / SAMPLES_PER_CELL``: their x, y and z as rows.
    toward_light : (3,) ndarray
        Direction from the scene to the (distant) light.
    cell_mm : float
        The shadow map's cell.
    light_radius_rad : float
        Half the angle the light subtends.
    max_blocker_mm : float
        The farthest an occluder stands from what it shadows (sets the widest penumbra).

    Returns
    -------
    (N,) ndarray
        1 fully lit, 0 in the umbra.
    """
    frame = light_frame(toward_light)
    widest = max(light_radius_rad * max_blocker_mm, cell_mm)
    # Rows of coordinates across the light and of height toward it (3, S): reductions along
    # a row, not down a column of 3.
    occ = rotate_rows(frame, occluders)
    rec = rotate_rows(frame, np.asarray(receivers, float).T)
    # The map spans every occluder and receiver, a filter's reach beyond; cell corner at 0.
    lo = np.minimum(occ[:2].min(axis=1), rec[:2].min(axis=1)) - widest - cell_mm
    hi = np.maximum(occ[:2].max(axis=1), rec[:2].max(axis=1)) + widest + cell_mm
    shape = np.ceil((hi - lo) / cell_mm).astype(int) + 1
    n = rotate_rows(frame, np.asarray(normals, float).T).T
    out = np.ones(rec.shape[1])
    # A receiver turned from the light gets none of its diffuse light, shadowed or not.
    todo = np.flatnonzero(n[:, 2] > 0)
    rec, n = rec[:, todo].T, n[todo]
    rec[:, :2] = (rec[:, :2] - lo) / cell_mm  # (N, 3): cells, cells, height mm
    slope = -n[:, :2] / np.maximum(n[:, 2:], MIN_FACING)  # the tangent plane's rise per mm
    u = ((occ[0] - lo[0]) / cell_mm).astype(np.int32)
    v = ((occ[1] - lo[1]) / cell_mm).astype(np.int32)
    height = np.full(shape[0] * shape[1], -np.inf)
    np.maximum.at(height, u * shape[1] + v, occ[2])
    # Within a cell the map holds its highest sample, up to a cell's diagonal up the slope.
    reach = np.linalg.norm(slope, axis=1)
    bias = CURVATURE_BIAS_MM + np.sqrt(2.0) * cell_mm * reach
    taps = sunflower_taps()

    def above_plane(at, radius):
        """How far the map stands above the tangent planes of the receivers ``at`` (an
        index or a slice) at each tap of a disc of ``radius`` (N, K)."""
        du, dv = radius[:, None] * taps[:, 0], radius[:, None] * taps[:, 1]  # (N, K) mm
        cell = ((rec[at, :1] + du / cell_mm).astype(np.int32) * shape[1]
                + (rec[at, 1:2] + dv / cell_mm).astype(np.int32))
        return height[cell] - (rec[at, 2:] + du * slope[at, :1] + dv * slope[at, 1:])

    search = above_plane(slice(None), np.full(len(rec), widest))
    blocked = search > bias[:, None]
    # Nothing stands above the plane anywhere within the widest penumbra: fully lit.
    shaded = np.flatnonzero(blocked.any(axis=1))
    blocker = (np.where(blocked[shaded], search[shaded], 0.0).sum(axis=1)
               / blocked[shaded].sum(axis=1))
    radius = np.clip(light_radius_rad * blocker, cell_mm, widest)
    out[todo[shaded]] = 1.0 - (above_plane(shaded, radius) > bias[shaded, None]).mean(axis=1)
    return out


def shadow_shading(normals, visibility, toward_lights, intensities, ambient, diffuse):
    """How much each vertex's shading keeps with the lights it cannot see taken out:
    (ambient + diffuse * sum_i I_i v_i max(0, n . l_i)) over the same with every v_i = 1
    (the renderer's Lambert terms; the specular highlight is the renderer's own).

    Parameters
    ----------
    normals : (N, 3) ndarray
    visibility : (L, N) ndarray
        ``light_visibility`` of each light.
    toward_lights : (L, 3) ndarray
        Unit directions to the lights.
    intensities : (L,) ndarray
    ambient, diffuse : float
        The surfaces' ambient and diffuse coefficients.

    Returns
    -------
    (N,) ndarray
        In (0, 1].
    """
    lambert = np.maximum(np.einsum("nk,lk->nl", np.asarray(normals, float),
                                   np.asarray(toward_lights, float)), 0.0)
    lit = lambert * np.asarray(intensities, float)  # (N, L)
    full = ambient + diffuse * lit.sum(axis=1)
    return (ambient + diffuse * (lit * np.asarray(visibility, float).T).sum(axis=1)) / full


#: The farthest an occluder stands above what it shadows (mm): the nose's tip over the
#: philtrum's root, about 20 mm, with room to spare; it bounds the widest penumbra.
MAX_BLOCKER_MM = 30.0


class SceneShadows:
    """The shadows the lights cast on a scene's surfaces, frame by frame.

    Parameters
    ----------
    rest_meshes : list of ((V, 3) ndarray, (F, 3) int ndarray)
        The surfaces that cast shadows, at rest (their triangles' sizes set the sampling).
    lights : list of ((3,) sequence, float)
        The render's lights (``render.lights``): directional, from each position toward the
        origin, and their intensities.
    light_size_deg : float
        The angle each light subtends (``render.light_size_deg``).
    cell_mm : float
        The shadow maps' cell (``render.shadow_cell_mm``).
    """

    def __init__(self, rest_meshes, lights, light_size_deg, cell_mm):
        self.cell_mm = float(cell_mm)
        self.samplers = [surface_samples(p, f, self.cell_mm / SAMPLES_PER_CELL)
                         for p, f in rest_meshes]
        lit = [(np.asarray(p, float), float(i)) for p, i in lights if float(i) > 0]
        self.toward = np.array([p / np.linalg.norm(p) for p, _ in lit]).reshape(-1, 3)
        self.intensity = np.array([i for _, i in lit])
        self.light_radius_rad = 0.5 * np.deg2rad(float(light_size_deg))

    def visibility(self, meshes, receivers, normals):
        """The fraction of each light each receiver sees (``light_visibility``), (L, N).

        Parameters
        ----------
        meshes : list of (V, 3) ndarray
            The shadow-casting surfaces posed this frame, in ``rest_meshes``' order.
        receivers : (N, 3) ndarray
        normals : (N, 3) ndarray
            Unit normals of the receivers.
        """
        # Each coordinate a sparse product of its own: rows, and no dense BLAS call.
        occluders = np.stack([np.concatenate([S @ np.asarray(p, float)[:, k] for S, p in
                                              zip(self.samplers, meshes, strict=True)])
                              for k in range(3)])
        return np.stack([
            light_visibility(receivers, normals, occluders, toward, self.cell_mm,
                             self.light_radius_rad, MAX_BLOCKER_MM) for toward in self.toward
        ]).reshape(len(self.toward), len(receivers))

    def shading(self, normals, visibility, ambient, diffuse):
        """``shadow_shading`` of receivers of one material under these lights, (N,)."""
        return shadow_shading(normals, visibility, self.toward, self.intensity, ambient,
                              diffuse)
