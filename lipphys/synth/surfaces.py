"""The speaker's surfaces as triangle meshes: the lips (the model's ring), the skin grown out
from their outer border, round ink dots, and the printed calibration target."""

from __future__ import annotations

import numpy as np

from lipphys.model import mesh
from lipphys.synth.subject import N_TAU, decal_params, grid_barycentric, params_nearest

#: Rim vertices of a round ink dot.
DOT_SIDES = 32
#: Rings of an ink dot painted on the independent subject's lips (``LipGeometry.ink``):
#: its triangles' chords (0.37 mm across the rings) then stay within about 0.02 mm of a lip
#: that curves on a 1 mm radius (the white roll).
DECAL_RINGS = 3
#: How far the painted ink lies above the lips' triangles (mm): above the chords' sag, far
#: below a pixel (about 0.3 mm here).
DECAL_LIFT_MM = 0.03


def lip_faces():
    """Faces of the visible lip ring (the strip inside the mouth is not rendered)."""
    m = mesh.build_mesh()
    return m.faces[m.face_region != mesh.REGION_STRIP]


def skin_faces(n_rows, n_cols=mesh.N_RING):
    """Faces of the skin ring grown outward from the outer vermilion border.

    Skin node ``r * n_cols + k`` is border column k, row r (row 0 = the lips' outer border).
    """
    k = np.arange(n_cols)
    faces = []
    for r in range(n_rows):
        a, b = r * n_cols + k, r * n_cols + (k + 1) % n_cols
        c, d = b + n_cols, a + n_cols
        faces += [np.stack([a, d, c], 1), np.stack([a, c, b], 1)]
    return np.concatenate(faces)


SKIN_SCALE = np.array([1.0, 1.25, 1.6, 2.1, 2.8, 3.6])


SKIN_RECESS_MM = np.array([0.0, 2.5, 6.0, 11.0, 18.0, 26.0])


def skin_points(head_lips, border=None):
    """Skin ring in head coordinates from the lips' outer border, (rows * B, 3).

    ``border`` lists the lip vertices of the outer border in order around the mouth
    (default: the model ring's row 0).
    """
    border = mesh.ring_node(np.arange(mesh.N_RING), 0) if border is None else border
    border = head_lips[border]
    # Scaled outward about the mouth's centre line (the head's z axis), recessed in depth.
    pts = border[None] * np.array([1, 1, 0]) * SKIN_SCALE[:, None, None]
    pts[..., 2] = border[None, :, 2] - SKIN_RECESS_MM[:, None]
    return pts.reshape(-1, 3)


#: The mouth's inside, a bag closing the lips' inner edge: its rings shrunk toward the edge's
#: centre (fraction kept) and set back behind it (mm), ending in one point.
MOUTH_BAG_SHRINK = np.array([1.0, 0.75, 0.0])
MOUTH_BAG_DEPTH_MM = np.array([0.0, 12.0, 24.0])


def mouth_bag_points(inner_edge):
    """The mouth's dark inside: a bag from the lips' inner edge into the head, (2 E + 1, 3).

    Rings of the edge (E points in order around the mouth) shrunk toward its centre and set
    back in depth (``MOUTH_BAG_SHRINK``, ``MOUTH_BAG_DEPTH_MM``), closed by one point. It
    starts on the lips' inner edge, so it closes the mouth exactly: seen only through the
    opening, never beside the lips (a rigid shape behind them would poke through the cheek
    beside a rounded mouth, or let the wall show through a wide-open one).
    """
    edge = np.asarray(inner_edge, float)
    centre = edge.mean(axis=0)
    rings = [centre + f * (edge - centre) - np.array([0.0, 0.0, d])
             for f, d in zip(MOUTH_BAG_SHRINK[:-1], MOUTH_BAG_DEPTH_MM[:-1], strict=True)]
    tip = centre - np.array([0.0, 0.0, MOUTH_BAG_DEPTH_MM[-1]])
    return np.concatenate(rings + [tip[None]])


def mouth_bag_faces(n_edge):
    """Triangles of ``mouth_bag_points`` for an inner edge of ``n_edge`` points, (4 E, 3)."""
    k = np.arange(n_edge)
    nxt = (k + 1) % n_edge
    quads = np.concatenate([np.stack([k, nxt, n_edge + nxt], -1),
                            np.stack([k, n_edge + nxt, n_edge + k], -1)])
    tip = np.full(n_edge, 2 * n_edge)
    return np.concatenate([quads, np.stack([n_edge + k, tip, n_edge + nxt], -1)])


#: The anatomical face (``speaker.face: anatomical``): rows from the lips' outer border (0)
#: to the face's outline (1), denser near the lips, where the skin moves with them.
FACE_ROWS = np.array([0.0, 0.05, 0.11, 0.19, 0.29, 0.42, 0.58, 0.78, 1.0])
#: The face's outline around the mouth, an ellipse: centre height, half width, half height
#: (mm; cheek to cheek about 120 mm, chin to above the nose's base about 96 mm).
FACE_OUTLINE_MM = (-6.0, 60.0, 48.0)
#: How far the lips' own motion carries into the skin (mm from the border).
FACE_FOLLOW_MM = 9.0


def face_relief(x, y):
    """Depth of the face's skin (head mm, z out of the face) at ``(x, y)``: the cheeks curving
    back, the philtrum's groove and columns under the nose, the nasolabial folds from the
    nose's wings past the mouth's corners, the mentolabial sulcus under the lower lip, the
    chin, and the rise toward the base of the nose. Measured adult proportions (philtrum
    about 11 mm wide, folds starting about 17 mm either side of the midline).

    Parameters
    ----------
    x, y : ndarray
        Head coordinates (mm), broadcastable.

    Returns
    -------
    ndarray
    """
    ax = np.abs(x)
    z = -0.009 * x ** 2 - 0.004 * np.minimum(y + 20.0, 0.0) ** 2
    band = np.exp(-((y - 16.0) / 6.0) ** 2)
    z = z + band * (0.8 * np.exp(-((ax - 5.5) / 1.6) ** 2) - 0.6 * np.exp(-(x / 2.2) ** 2))
    # Nasolabial folds: a crease along the line from (17, 22) to (31, -6) mm, the cheek
    # standing out beyond it.
    t = np.clip(((ax - 17.0) * 14.0 + (y - 22.0) * -28.0) / (14.0 ** 2 + 28.0 ** 2), 0.0, 1.0)
    dx, dy = ax - (17.0 + 14.0 * t), y - (22.0 - 28.0 * t)
    dist = np.hypot(dx, dy) * np.sign(dx * 28.0 + dy * 14.0)
    along = np.sin(np.pi * t) ** 0.5
    z = z + along * (-1.6 * np.exp(-(dist / 2.5) ** 2) + 2.2 / (1.0 + np.exp(-dist / 3.0)))
    z = z - 2.0 * np.exp(-((y + 21.0) / 3.5) ** 2) * np.exp(-(x / 16.0) ** 2)
    z = z + 5.0 * np.exp(-(x / 14.0) ** 2 - ((y + 37.0) / 9.0) ** 2)
    return z + 4.0 * np.exp(-(x / 13.0) ** 2 - ((y - 30.0) / 8.0) ** 2)


def face_rest_points(border_rest):
    """The face at rest around the lips' outer border, (rows * B, 3) head mm.

    Each border point's row runs straight out from the mouth's centre to the face's outline;
    the depth passes from the border's own to ``face_relief``'s.
    """
    b = np.asarray(border_rest, float)
    cy, hw, hh = FACE_OUTLINE_MM
    d = b[:, :2] / np.linalg.norm(b[:, :2], axis=1, keepdims=True)
    # Distance along d from the mouth's centre to the outline ((x/hw)^2 + ((y-cy)/hh)^2 = 1).
    qa = (d[:, 0] / hw) ** 2 + (d[:, 1] / hh) ** 2
    qb = -2 * d[:, 1] * cy / hh ** 2
    qc = (cy / hh) ** 2 - 1.0
    rho = (-qb + np.sqrt(qb ** 2 - 4 * qa * qc)) / (2 * qa)
    r = FACE_ROWS[:, None, None]
    xy = b[None, :, :2] + r * (rho[None, :, None] * d[None] - b[None, :, :2])
    w = r[..., 0] ** 0.6
    z = (1 - w) * b[None, :, 2] + w * (face_relief(xy[..., 0], xy[..., 1]) + b[:, 2].max())
    return np.concatenate([xy, z[..., None]], axis=-1).reshape(-1, 3)


def face_points(lips, border, border_rest, rest_face):
    """The face this frame: the skin near the lips follows their border's motion (fading over
    ``FACE_FOLLOW_MM``), and the chin and the skin below the mouth follow the lower lip's mean
    motion (the jaw), (rows * B, 3) head mm."""
    B = len(border)
    move = lips[border] - border_rest  # (B, 3)
    face = rest_face.reshape(len(FACE_ROWS), B, 3)
    gap = np.linalg.norm(face[..., :2] - border_rest[None, :, :2], axis=-1)
    near = np.exp(-gap / FACE_FOLLOW_MM)[..., None]
    lower = border_rest[:, 1] < 0
    jaw = move[lower].mean(axis=0) if lower.any() else np.zeros(3)
    y = face[..., 1:2]
    below = np.clip(-(y + 2.0) / 12.0, 0.0, 1.0)
    below = below * below * (3 - 2 * below)
    out = face + near * move[None] + (1 - near) * below * jaw
    return out.reshape(-1, 3)


#: The nose's mark is on its tip, facing this way (head coordinates, unit).
NOSE_MARK_NORMAL = np.array([0.0, -0.35, 1.0]) / np.hypot(0.35, 1.0)
#: The nose's shape (head mm): its height (the base of the alae to the bridge), the half
#: width at the alae and at the bridge, and how far the tip, the bridge and the alae stand
#: out of the face. The result is 41 mm across the alae and stands 21 mm out of the face at
#: the tip. Measured adult noses: 43.2 +- 3.8 and 40.7 +- 3.7 mm across the alae (al-al) in
#: the two groups of Table 9 of doi:10.1186/s40902-019-0191-7 (Maxillofac Plast Reconstr
#: Surg 2019), whose mouth widths (ch-ch, 55.9 +- 3.3 and 52.0 +- 4.0 mm) bracket the
#: configured lips' 50 mm.
NOSE_HEIGHT_MM = 24.0
NOSE_HALF_WIDTH_MM = (32.0, 5.5)
NOSE_DEPTH_MM = {"bridge": 6.0, "tip": 13.0, "alae": 3.0, "back": 3.0}


def unit_sphere(rings=14, sides=24):
    """A UV sphere of radius 1: points (2 + rings * sides, 3) and triangles (F, 3), wound
    counter-clockwise seen from outside."""
    theta = np.pi * (np.arange(rings) + 1) / (rings + 1)
    phi = 2 * np.pi * np.arange(sides) / sides
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    ring = np.stack([st * np.cos(phi), st * np.sin(phi), np.broadcast_to(ct, (rings, sides))],
                    axis=-1).reshape(-1, 3)
    points = np.concatenate([[[0.0, 0.0, 1.0]], ring, [[0.0, 0.0, -1.0]]])
    r, k = np.meshgrid(np.arange(rings - 1), np.arange(sides), indexing="ij")
    a = 1 + r * sides + k
    b = 1 + r * sides + (k + 1) % sides
    c, d = a + sides, b + sides
    k = np.arange(sides)
    top = np.column_stack([np.zeros(sides, int), 1 + k, 1 + (k + 1) % sides])
    last = len(points) - 1
    bottom = np.column_stack([np.full(sides, last), 1 + (rings - 1) * sides + (k + 1) % sides,
                              1 + (rings - 1) * sides + k])
    quads = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3),
                            np.stack([b, c, d], -1).reshape(-1, 3)])
    return points, np.concatenate([top, quads, bottom])


def nose_surface(mark, normal=NOSE_MARK_NORMAL):
    """The nose carrying its mark, one smooth closed surface, head coordinates.

    A sphere's grid (``unit_sphere``) shaped into a nose: narrow at the bridge and wide at
    the alae, the tip standing out low on the midline, the alae bulging either side of it,
    the back flattened into the face (41 mm across the alae). The nose is placed so
    that its vertex whose normal is closest to ``normal`` on the midline's front lies on the
    mark.

    Parameters
    ----------
    mark : (3,) ndarray
        The nose mark (head mm).
    normal : (3,) ndarray
        The mark's facing (the ink dot's normal).

    Returns
    -------
    points, normals : (M, 3) ndarray
        Vertices and unit vertex normals (the faces' averaged, as the renderer shades them).
    faces : (F, 3) ndarray of int
    mark_normal : (3,) ndarray
        The surface's normal at the mark (the ink dot lies flat on it).
    """
    sphere, faces = unit_sphere(rings=21, sides=32)  # odd: a ring on the midline
    # The sphere's poles on the x axis (the sides), so that its even middle spans the face.
    X, Y, Z = sphere[:, 2], sphere[:, 0], sphere[:, 1]  # a cyclic swap keeps the winding
    bottom, top = NOSE_HALF_WIDTH_MM
    width = top + (bottom - top) * ((1 - Y) / 2) ** 1.3
    d = NOSE_DEPTH_MM
    front = (d["bridge"]
             + d["tip"] * np.exp(-((Y + 0.3) / 0.5) ** 2) * (1 - X ** 2) ** 2
             + d["alae"] * np.exp(-((np.abs(X) - 0.8) / 0.25) ** 2 - ((Y + 0.7) / 0.3) ** 2))
    depth = np.where(Z > 0, Z * front, Z * d["back"])
    points = np.column_stack([X * width, Y * 0.5 * NOSE_HEIGHT_MM, depth])
    normals = vertex_normals(points, faces, area_weighted=False)
    midline = np.flatnonzero((np.abs(X) < 1e-9) & (Z > 0))
    at = midline[np.argmax(normals[midline] @ np.asarray(normal, float))]
    return points + (np.asarray(mark, float) - points[at]), normals, faces, normals[at]


def vertex_normals(points, faces, area_weighted=True):
    """Vertex normals of a triangle mesh: the normalized sum of its faces' normals.

    Parameters
    ----------
    points : (N, 3) ndarray
    faces : (F, 3) ndarray of int
    area_weighted : bool
        Weight each face by its area; false: every face alike (unit face normals, VTK's
        ``vtkPolyDataNormals``, which the renderer's smooth shading used).

    Returns
    -------
    (N, 3) ndarray
    """
    p = points[faces]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    if not area_weighted:
        fn = fn / (np.linalg.norm(fn, axis=1, keepdims=True) + 1e-300)
    # Summed per vertex by bincount (four times faster than ``np.add.at``), corner by corner
    # in face order: the same additions in the same order, so the same bits.
    corners = faces.T.ravel()
    n = np.column_stack([np.bincount(corners, weights=np.tile(fn[:, k], 3),
                                     minlength=len(points)) for k in range(3)])
    return n / (np.linalg.norm(n, axis=1, keepdims=True) + 1e-300)


def disc_points(centres, normals, radius, sides=DOT_SIDES):
    """Round flat dots: centre vertex plus ``sides`` rim vertices per dot, (M * (sides+1), 3)."""
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    ref = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    a = np.cross(n, ref)
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = np.cross(n, a)
    ang = 2 * np.pi * np.arange(sides) / sides
    rim = centres[:, None] + radius * (np.cos(ang)[None, :, None] * a[:, None]
                                       + np.sin(ang)[None, :, None] * b[:, None])
    return np.concatenate([centres[:, None], rim], axis=1).reshape(-1, 3)


def disc_faces(n_dots, sides=DOT_SIDES):
    base = np.arange(n_dots)[:, None] * (sides + 1)
    i = np.arange(sides)
    tri = np.stack([np.zeros(sides, int), 1 + i, 1 + (i + 1) % sides], 1)
    return (base[:, :, None] + tri[None]).reshape(-1, 3)


def decal_faces(n_dots, rings, sides=DOT_SIDES):
    """Triangles of ``n_dots`` ink decals, each a centre vertex and ``rings`` rings of
    ``sides`` vertices (``subject.decal_params`` order): a fan to the first ring, then
    quads between rings."""
    i = np.arange(sides)
    j = (i + 1) % sides
    tri = [np.stack([np.zeros(sides, int), 1 + i, 1 + j], 1)]
    for k in range(rings - 1):
        lo, hi = 1 + k * sides, 1 + (k + 1) * sides
        tri += [np.stack([lo + i, hi + i, hi + j], 1), np.stack([lo + i, hi + j, lo + j], 1)]
    tri = np.concatenate(tri)
    base = np.arange(n_dots)[:, None, None] * (1 + rings * sides)
    return (base + tri[None]).reshape(-1, 3)


def checkerboard(inner_corners, square_mm):
    """A printed checkerboard with a one-square white margin, as a coloured mesh.

    Parameters
    ----------
    inner_corners : (2,) tuple of int
        Inner corners per row and column (OpenCV's ``patternSize``).
    square_mm : float

    Returns
    -------
    points : (P, 3) ndarray
        Board-frame vertices (z = 0), the first inner corner at the origin.
    faces : (F, 3) ndarray of int
    colours : (F, 3) uint8 ndarray
    corners : (nx * ny, 3) ndarray
        Inner corners in OpenCV's row-major order.
    """
    nx, ny = inner_corners
    sq_x, sq_y = nx + 3, ny + 3  # nx + 1 squares, plus the margin on each side
    gx, gy = np.meshgrid(np.arange(sq_x + 1), np.arange(sq_y + 1))
    pts = np.column_stack([(gx.ravel() - 2) * square_mm, (gy.ravel() - 2) * square_mm,
                           np.zeros(gx.size)])
    i, j = np.meshgrid(np.arange(sq_x), np.arange(sq_y))
    i, j = i.ravel(), j.ravel()
    a = j * (sq_x + 1) + i
    b, c, d = a + 1, a + sq_x + 2, a + sq_x + 1
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    margin = (i == 0) | (j == 0) | (i == sq_x - 1) | (j == sq_y - 1)
    black = ~margin & ((i + j) % 2 == 0)
    colour = np.where(black[:, None], 20, 235).astype(np.uint8).repeat(3, 1)
    cx, cy = np.meshgrid(np.arange(nx), np.arange(ny))
    corners = np.column_stack([cx.ravel() * square_mm, cy.ravel() * square_mm,
                               np.zeros(cx.size)])
    return pts, faces, np.concatenate([colour, colour]), corners


def marker_normals(nodes, marker_nodes):
    """Surface normals at the marks, (..., 16, 3), from lip nodes (..., 204, 3)."""
    faces = lip_faces()
    nodes = np.asarray(nodes, dtype=float)
    flat = nodes.reshape(-1, nodes.shape[-2], 3)
    out = np.array([vertex_normals(n[: mesh.N_LIP_NODES], faces)[marker_nodes] for n in flat])
    return out.reshape(nodes.shape[:-2] + (len(marker_nodes), 3))


class LipGeometry:
    """The subject's lips as the renderer and the occlusion test need them, for either kind
    of subject: the model's ring scaled (``speaker.subject: model``) or the independent
    high-resolution surface (``surface``, ``lipphys.synth.subject``).

    Parameters
    ----------
    truth : dict
        From ``lipphys.synth.speaker.simulate``.
    marker_nodes : (16,) ndarray of int
    """

    def __init__(self, truth, marker_nodes):
        self.surface = "surface_faces" in truth
        self.truth, self.marker_nodes = truth, np.asarray(marker_nodes)
        if self.surface:
            self.faces = np.asarray(truth["surface_faces"])
            self.n_vertices = truth["surface_head"].shape[1]
            self.border = np.arange(self.n_vertices // N_TAU) * N_TAU
            self.inner = self.border + N_TAU - 1
        else:
            self.faces = lip_faces()
            self.n_vertices = mesh.N_LIP_NODES
            self.border = mesh.ring_node(np.arange(mesh.N_RING), 0)
            self.inner = mesh.ring_node(np.arange(mesh.N_RING), mesh.N_ACROSS - 1)
        self.anatomical = str(truth.get("face", "ring")) == "anatomical"
        if self.anatomical:
            rest = truth["surface_rest_head"] if self.surface else truth["rest_head"]
            self.border_rest = np.asarray(rest)[self.border]
            self.rest_face = face_rest_points(self.border_rest)

    def rest_lips(self):
        """The lip vertices at rest, head coordinates, (V, 3) (what the texture is fixed to)."""
        t = self.truth
        return np.asarray(t["surface_rest_head"] if self.surface
                          else t["rest_head"][:mesh.N_LIP_NODES], float)

    def lips(self, f):
        """Frame ``f``'s lip vertices in head coordinates, (V, 3)."""
        t = self.truth
        return t["surface_head"][f] if self.surface else t["head_nodes"][f][:mesh.N_LIP_NODES]

    def ink(self, lips, marks, radius):
        """Where the independent subject's ink dots lie on a frame's lips (``lips (V, 3)``,
        its grid vertices; or ``(T, V, 3)``, T frames' with their marks ``(T, 16, 3)``), as
        vertices and weights of the lips' triangles, ([T,] 16, K, 3) each: a round dot of
        ``radius`` mm around each mark on the lips as they are (``subject.decal_params``,
        ``DECAL_RINGS`` rings of ``DOT_SIDES``), centred where
        the triangles pass nearest the mark (``subject.params_nearest``). It keeps its size:
        the surface's parameters, which carry the marks, stretch by up to 1.9 times within a
        dot's width as the lips move, which its articulation does not claim of the tissue."""
        centre = params_nearest(lips, self.truth["mark_params"], marks)
        return grid_barycentric(decal_params(centre, lips, radius, DECAL_RINGS, DOT_SIDES))

    def marks(self, f, lips=None):
        """Frame ``f``'s 16 marks and their unit surface normals, head coordinates."""
        if self.surface:
            return self.truth["marks_head"][f], self.truth["mark_normals_head"][f]
        lips = self.lips(f) if lips is None else lips
        return lips[self.marker_nodes], vertex_normals(lips, self.faces)[self.marker_nodes]

    def world_mark_normals(self):
        """The marks' normals in world coordinates, (T, 16, 3)."""
        if self.surface:
            return np.einsum("tij,tnj->tni", self.truth["head_R"],
                             self.truth["mark_normals_head"])
        return marker_normals(self.truth["nodes"], self.marker_nodes)

    @property
    def n_skin(self):
        """Vertices of the skin mesh."""
        return (len(FACE_ROWS) if self.anatomical else len(SKIN_SCALE)) * len(self.border)

    def skin_faces(self):
        return skin_faces(self.n_skin // len(self.border) - 1, len(self.border))

    def mouth(self, lips):
        """The mouth's inside this frame, head coordinates (``mouth_bag_points``)."""
        return mouth_bag_points(lips[self.inner])

    def skin(self, lips):
        """The skin around the lips this frame, head coordinates: the ring grown from the
        border (``speaker.face: ring``) or the anatomical face (``anatomical``)."""
        if self.anatomical:
            return face_points(lips, self.border, self.border_rest, self.rest_face)
        return skin_points(lips, self.border)
