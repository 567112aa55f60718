"""Image formation: the synthetic speaker filmed by one camera beside a mirror (pyvista).

Each frame is one image: the mirror view on the left (as the real camera sees it, i.e.
flipped), the direct view on the right, as in the paper's figures 3 and 5. The mirror view is
rendered through the flipped virtual camera (an ordinary right-handed camera, see
``lipphys.core.geometry``) and flipped back, then composited inside the mirror's outline. After
rendering: blur, sensor noise, 8-bit quantization; the video codec adds the lossy part.
"""

from __future__ import annotations

import logging

import cv2
import numpy as np

from lipphys.core.geometry import Camera, Mirror, flipped_virtual_camera
from lipphys.core.marks import N_LIP_MARKS, N_POINTS
from lipphys.core.rng import stage_rng
from lipphys.model import mesh
from lipphys.synth.scene import mirror_polygon
from lipphys.synth.shadows import SceneShadows
from lipphys.synth.surfaces import (
    DECAL_LIFT_MM,
    DECAL_RINGS,
    DOT_SIDES,
    LipGeometry,
    decal_faces,
    disc_faces,
    disc_points,
    mouth_bag_faces,
    nose_surface,
    vertex_normals,
)
from lipphys.synth.texture import lip_albedo, planar_tcoords, skin_albedo

log = logging.getLogger("lipphys")

LIP_RGB = (176, 82, 88)
SKIN_RGB = (222, 172, 142)
INK_RGB = (28, 26, 48)
CAVITY_RGB = (52, 18, 22)
TEETH_RGB = (236, 232, 214)
WALL_RGB = (96, 104, 112)
#: Near and far planes of every view [mm]: the face is 0.3-1 m from the camera and the mirror.
CLIPPING_RANGE_MM = (50.0, 3000.0)
#: The face's Lambert coefficients (the shadows take the lights' diffuse shares out of them).
MATERIAL = dict(diffuse=0.85, ambient=0.18)
#: The ink's (matte, darker).
DOT_MATERIAL = dict(diffuse=0.6, ambient=0.3)
#: Where unused occluders wait, head coordinates [mm]: beyond the far plane of every view,
#: so that they are clipped before they are rasterized.
PARKED_MM = (0.0, 0.0, -10000.0)


class TwoViewRenderer:
    """Off-screen renderer of a scene through the direct camera and the mirror.

    Each view is rendered in a window onto its camera's image -- the whole direct image and
    the columns of the mirror's outline by default, or movable boxes of a fixed size -- at
    ``supersample`` x ``supersample`` samples per pixel averaged over each pixel (a sensor
    integrates light over a pixel's area; one sample per pixel would alias edges), and with
    ``multi_samples`` samples per pixel of the rasterizer's multisample anti-aliasing on the
    edges of what it draws. Pixels outside the windows show the empty wall, dimmed inside
    the mirror's outline.

    Parameters
    ----------
    camera : Camera
    mirror : Mirror
    actors : list of (pyvista.PolyData, dict) or (pyvista.PolyData, dict, bool)
        Meshes and their ``add_mesh`` properties (a ``texture`` as an (H, W, 3) uint8
        image); the caller moves them between renders by assigning ``.points``. A true third
        item pushes the surface back a hair in depth (polygon offset), so that what lies on
        it (the ink dots) always wins.
    cfg : dict
        The ``render`` section of the config (lights, mirror reflectance).
    supersample : int
        Samples per pixel along each axis.
    multi_samples : int
        Multisample anti-aliasing samples per pixel, 0 = none (Mesa's llvmpipe gives at most
        4: a request of 8 renders as 4).
    box_sizes : ((2,), (2,)) tuple of int pairs, optional
        (width, height) of the direct and of the mirror view's movable window (see
        ``render``; ``board_boxes`` gives them); default: the fixed windows.
    """

    def __init__(self, camera: Camera, mirror: Mirror, actors, cfg, supersample=1,
                 multi_samples=0, box_sizes=None):
        self.camera, self.mirror, self.cfg = camera, mirror, cfg
        self.virtual = flipped_virtual_camera(camera, mirror)
        self.supersample = int(supersample)
        W, H = camera.size
        poly = mirror_polygon(camera, mirror)
        mask = np.zeros((H, W), np.uint8)
        cv2.fillConvexPoly(mask, np.round(poly * 16).astype(np.int32), 1, cv2.LINE_AA, 4)
        self.mirror_mask = mask.astype(bool)[..., None]
        # As 0/1 bytes for cv2.copyTo: the mirror view goes inside, the direct view outside.
        self._inside, self._outside = mask, (1 - mask).astype(np.uint8)
        wall = np.asarray(WALL_RGB, np.float32)
        self.background = np.where(self.mirror_mask, np.float32(cfg["mirror_reflectance"])
                                   * wall, wall).astype(np.float32)
        self._blurred = {}
        if box_sizes is None:
            # The mirror view is only needed inside the mirror's outline: render just the
            # columns of its bounding box (in the flipped camera's own image).
            u_lo = int(np.clip(np.floor(poly[:, 0].min()) - 2, 0, W - 1))
            u_hi = int(np.clip(np.ceil(poly[:, 0].max()) + 3, u_lo + 1, W))
            self.sizes = ((W, H), (u_hi - u_lo, H))
            self.default_boxes = ((0, 0), (W - u_hi, 0))
        else:
            self.sizes = tuple((int(w), int(h)) for w, h in box_sizes)
            if len(self.sizes) != 2 or not all(0 < w <= W and 0 < h <= H
                                               for w, h in self.sizes):
                raise ValueError(f"render boxes {box_sizes} are not two boxes that fit a "
                                 f"{W}x{H} image")
            self.default_boxes = None
        # Each mesh's actor in every window, by the mesh (``actors_of``).
        self._actors = {}
        self.plotters = [self._window(w, h, actors, cfg, multi_samples) for w, h in self.sizes]

    def _window(self, w, h, actors, cfg, multi_samples):
        """One view's off-screen window of ``w`` x ``h`` image pixels (times the
        supersampling), its meshes and lights: a ``pyvista.Plotter``."""
        import pyvista as pv

        s = self.supersample
        pl = pv.Plotter(off_screen=True, window_size=(s * w, s * h), lighting="none")
        pl.set_background([c / 255 for c in WALL_RGB])
        # Set, not left to pyvista's theme: its default (8, or $PYVISTA_MULTI_SAMPLES)
        # would make the images depend on the environment.
        pl.render_window.SetMultiSamples(int(multi_samples))
        # The frame is read from the render buffer (``rendered_pixels``), never shown:
        # VTK's buffer swap would resolve the samples again with a shader of its own
        # (9 ms a view, a third of a footage window's render).
        pl.render_window.SetSwapBuffers(False)
        for poly_data, props, *pushed_back in actors:
            if isinstance(props.get("texture"), np.ndarray):
                # One texture per window: a VTK texture shared by two windows' contexts
                # is uploaded again at every render. Nearest texels: about one per
                # pixel, and the four samples of each pixel average them (llvmpipe's
                # bilinear filtering costs six times as much per frame).
                props = dict(props, texture=pv.Texture(props["texture"]))
            actor = pl.add_mesh(poly_data, **props)
            feed_mapper(actor, poly_data, props.get("scalars"))
            self._actors.setdefault(id(poly_data), []).append(actor)
            if pushed_back and pushed_back[0]:
                mapper = actor.GetMapper()
                mapper.SetResolveCoincidentTopologyToPolygonOffset()
                mapper.SetRelativeCoincidentTopologyPolygonOffsetParameters(2.0, 4.0)
        for pos, intensity in cfg["lights"]:
            pl.add_light(pv.Light(position=pos, focal_point=(0, 0, 0), intensity=intensity,
                                  light_type="scene light"))
        return pl

    def actors_of(self, poly_data):
        """The actors showing ``poly_data`` (one of the meshes given), one per window."""
        return self._actors[id(poly_data)]

    def render(self, boxes=None):
        """The raw frame: the mirror's outline from the (flipped-back) mirror view, the rest
        direct.

        Parameters
        ----------
        boxes : ((2,), (2,)) tuple of int pairs, optional
            Top-left pixel (u, v) of the direct window in the frame and of the mirror window
            in the flipped mirror image; required with ``box_sizes``, ignored without.

        Returns
        -------
        (H, W, 3) float32 ndarray, 0..255
        """
        if self.default_boxes is not None:
            boxes = self.default_boxes
        elif boxes is None:
            raise ValueError("this renderer has movable windows: give their boxes")
        W = self.camera.size[0]
        s = self.supersample
        out = self.background.copy()
        refl = np.float32(self.cfg["mirror_reflectance"])
        for view, (pl, cam, (w, h), (u0, v0)) in enumerate(zip(
                self.plotters, (self.camera, self.virtual), self.sizes, boxes, strict=True)):
            set_vtk_camera(pl.camera, cam, (u0, u0 + w), (v0, v0 + h), s)
            pl.ren_win.Render()
            img = pixel_means(rendered_pixels(pl.ren_win, s * w, s * h), s)
            # cv2.copyTo writes into the frame's view in place (three times np.copyto's speed).
            if view == 0:
                cv2.copyTo(img, self._outside[v0:v0 + h, u0:u0 + w], out[v0:v0 + h, u0:u0 + w])
            else:
                a = W - u0 - w  # the flipped image's columns [u0, u0 + w) in the raw frame
                cv2.copyTo(np.ascontiguousarray(refl * img[:, ::-1]),
                           self._inside[v0:v0 + h, a:a + w], out[v0:v0 + h, a:a + w])
        return out

    def regions(self, boxes):
        """The frame's boxes a render with ``boxes`` draws into, [(u, v, w, h), ...]; outside
        them the frame is ``background``. None for the fixed windows (the direct view is the
        whole frame)."""
        if self.default_boxes is not None:
            return None
        W = self.camera.size[0]
        (u, v), (um, vm) = boxes
        (w, h), (wm, hm) = self.sizes
        return [(u, v, w, h), (W - um - wm, vm, wm, hm)]

    def blurred_background(self, sigma_px):
        """The empty frame (wall, dimmed in the mirror) blurred, (H, W, 3) float32 (blurred
        once per sigma: every frame of the clip composes over it)."""
        if sigma_px not in self._blurred:
            self._blurred[sigma_px] = cv2.GaussianBlur(self.background, (0, 0), sigma_px)
        return self._blurred[sigma_px]

    def close(self):
        for pl in self.plotters:
            pl.close()


def feed_mapper(actor, poly_data, scalars=None):
    """Give ``actor``'s mapper the mesh itself as its input, its colours the array named
    ``scalars`` (point or cell data), as ``pyvista.Plotter.add_mesh`` had them.

    pyvista puts Python algorithms between a mesh and its mapper (shallow copies that set
    the active scalars and pass the normals given through); they run again at every render
    of a mesh that moved, 6 ms a view of the speaker's scene. The image is the same.
    """
    mapper = actor.GetMapper()
    if scalars is not None:
        if scalars in poly_data.point_data:
            mapper.SetScalarModeToUsePointFieldData()
        else:
            mapper.SetScalarModeToUseCellFieldData()
        mapper.SelectColorArray(scalars)
    mapper.SetInputData(poly_data)


def pixel_means(samples, s):
    """Each pixel's mean of its ``s`` x ``s`` supersamples.

    Parameters
    ----------
    samples : (s * h, s * w, 3) uint8 ndarray
    s : int
        Samples per pixel along each axis, 1..16.

    Returns
    -------
    (h, w, 3) float32 ndarray
        The same values as ``samples.reshape(h, s, w, s, 3).mean(axis=(1, 3))`` in float32
        (sums of at most 256 bytes are exact in uint16 and in float32, and both divide the
        same sum once), summed over strided views at six times its speed.
    """
    if s == 1:
        return samples.astype(np.float32)
    total = samples[::s, ::s].astype(np.uint16)
    for i in range(s):
        for j in range(s):
            if i or j:
                total += samples[i::s, j::s]
    return total.astype(np.float32) / np.float32(s * s)


def rendered_pixels(render_window, width, height):
    """The rendered image of an off-screen window, (height, width, 3) uint8, rows downward.

    Read from the render buffer (the window does not swap it to the front): a multisampled
    buffer is resolved by a framebuffer blit, each pixel the plain mean of its samples, as a
    sensor integrates the light over a pixel's area and as the supersampling and the blur
    average. (VTK's swap resolves with a shader that averages the samples as gamma-2.2
    colours, which brightens dark edges: the shading the renderer computes is linear in the
    light.)
    """
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonCore import vtkUnsignedCharArray

    pixels = vtkUnsignedCharArray()
    render_window.GetPixelData(0, 0, width - 1, height - 1, 0, pixels, 0)
    return vtk_to_numpy(pixels).reshape(height, width, 3)[::-1]


def set_vtk_camera(vtk_camera, cam, columns=None, rows=None, supersample=1):
    """Make a VTK camera render exactly the pinhole ``cam`` (or a box of its image).

    Parameters
    ----------
    vtk_camera : pyvista.Camera
    cam : Camera
    columns, rows : (2,) tuple of int, optional
        Render only image columns ``[a, b)`` and rows ``[c, d)``; the window must be
        ``supersample * (b - a)`` by ``supersample * (d - c)`` pixels.
    supersample : int
        Window pixels per image pixel along each axis: window pixel centre ``i`` samples the
        image at ``a + (i + 0.5) / supersample - 0.5``.
    """
    W, H = cam.size
    a, b = columns if columns is not None else (0, W)
    c, d = rows if rows is not None else (0, H)
    s = int(supersample)
    w, h = s * (b - a), s * (d - c)
    f = s * cam.K[1, 1]
    cx, cy = s * (cam.K[0, 2] - a + 0.5) - 0.5, s * (cam.K[1, 2] - c + 0.5) - 0.5
    # VTK's own setters: pyvista's ``position`` also recomputes the clipping range from
    # every actor's bounds (about 12 ms a call), which is set here anyway.
    vtk_camera.SetPosition(*cam.centre)
    vtk_camera.SetFocalPoint(*(cam.centre + 100.0 * cam.R[2]))
    vtk_camera.SetViewUp(*(-cam.R[1]))
    vtk_camera.SetViewAngle(float(np.degrees(2 * np.arctan(0.5 * h / f))))
    # VTK's window centre is the window's centre relative to the optical axis, in normalized
    # coordinates (pixel centres at (u + 0.5) / w of the window, v downward).
    vtk_camera.SetWindowCenter(1 - 2 * (cx + 0.5) / w, 2 * (cy + 0.5) / h - 1)
    vtk_camera.SetClippingRange(*CLIPPING_RANGE_MM)


class SpeakerScene:
    """The speaker's face as meshes: lips, skin, nose, mouth cavity, ink dots, occluders.

    Parameters
    ----------
    cfg : dict
        The ``render`` section of the config.
    geometry : LipGeometry
        The subject's lips (their triangles and outer border).
    seed : int
        Top-level seed; the skin's and the lips' texture come from its own stream.
    """

    def __init__(self, cfg, geometry, seed=0):
        import pyvista as pv

        self.cfg, self.geometry = cfg, geometry
        self.lips = mesh.to_polydata(np.zeros((geometry.n_vertices, 3)), geometry.faces)
        self.skin = mesh.to_polydata(np.zeros((geometry.n_skin, 3)), geometry.skin_faces())
        # The texture is fixed to the rest face, so it moves with the skin and the lips.
        rest = geometry.rest_lips()
        self.lips.active_texture_coordinates = planar_tcoords(rest)
        self.skin.active_texture_coordinates = planar_tcoords(geometry.skin(rest))
        rng = stage_rng(seed, "render-texture")
        self.textures = {"skin": skin_albedo(rng, SKIN_RGB, cfg["skin_texture_contrast"]),
                         "lips": lip_albedo(rng, LIP_RGB, cfg["lip_texture_contrast"])}
        # The independent subject's ink lies on its lips (``LipGeometry.ink``); the model's
        # subject and the nose carry flat discs.
        if not geometry.surface:
            self.dots = mesh.to_polydata(np.zeros((N_POINTS * (DOT_SIDES + 1), 3)),
                                         disc_faces(N_POINTS))
        else:
            n_lip = N_LIP_MARKS * (1 + DECAL_RINGS * DOT_SIDES)
            self.dots = mesh.to_polydata(
                np.zeros((n_lip + DOT_SIDES + 1, 3)),
                np.concatenate([decal_faces(N_LIP_MARKS, DECAL_RINGS),
                                disc_faces(1) + n_lip]))
        # The nose is rigid: made once here for the clip's nose mark, posed by set_pose.
        self._nose_head = np.array(geometry.truth["nose_head"], float)
        self._nose_shape = nose_surface(self._nose_head)
        nose, _, nose_faces, _ = self._nose_shape
        self.nose = mesh.to_polydata(np.zeros((len(nose), 3)), nose_faces)
        self.nose.active_texture_coordinates = planar_tcoords(nose)
        self.cavity = mesh.to_polydata(np.zeros((2 * len(geometry.inner) + 1, 3)),
                                       mouth_bag_faces(len(geometry.inner)))
        occ = pv.Sphere(radius=1.0, theta_resolution=16, phi_resolution=12)
        occ_f = occ.faces.reshape(-1, 4)[:, 1:]
        self.occ_template = occ.points.copy()
        self.occluders = mesh.to_polydata(
            np.zeros((N_LIP_MARKS * occ.n_points, 3)),
            np.concatenate([occ_f + i * occ.n_points for i in range(N_LIP_MARKS)]))
        self.occluders_in_use = np.zeros(self.occluders.n_points, bool)  # set by set_pose
        # The occluders' exact normals, turned with the head by set_pose.
        self.occ_normals = np.tile(np.asarray(occ.point_data["Normals"], float),
                                   (N_LIP_MARKS, 1))
        self._lip_faces = np.asarray(geometry.faces)
        self._skin_faces = np.asarray(geometry.skin_faces())
        # The lips, the face and the nose cast shadows on each other and on the ink; the
        # renderer multiplies each vertex's colour (``shade``) into its texture.
        self.shadows = SceneShadows(
            [(rest, self._lip_faces), (geometry.skin(rest), self._skin_faces),
             (nose, nose_faces)], cfg["lights"], cfg["light_size_deg"],
            cfg["shadow_cell_mm"])
        for part in (self.lips, self.skin, self.nose):
            part.point_data["shade"] = np.full((part.n_points, 3), 255, np.uint8)
        self.dots.point_data["shade"] = np.tile(np.array(INK_RGB, np.uint8),
                                                (self.dots.n_points, 1))

    @property
    def dot_radius_mm(self):
        """The ink dots' radius (``render.dot_diameter_mm`` / 2)."""
        return 0.5 * float(self.cfg["dot_diameter_mm"])

    def actors(self):
        spec = dict(smooth_shading=True, specular=0.25, specular_power=18, **MATERIAL)

        def rgb(c):
            return [v / 255 for v in c]

        def textured(name):
            return dict(texture=self.textures[name], scalars="shade", rgb=True, **spec)

        # The lips are pushed back a hair in depth so that the dots lying on them always win.
        return [
            (self.lips, textured("lips"), True),
            (self.skin, textured("skin")),
            (self.nose, textured("skin")),
            (self.cavity, dict(color=rgb(CAVITY_RGB), ambient=0.3, diffuse=0.5)),
            (self.dots, dict(scalars="shade", rgb=True, specular=0.1, **DOT_MATERIAL)),
            (self.occluders, dict(color=rgb(TEETH_RGB), **spec)),
        ]

    def set_pose(self, lips, head_R, head_t, nose_head, marks, mark_normals, occluded,
                 shading=True, ink_place=None):
        """Move every mesh to one frame.

        Parameters
        ----------
        lips : (V, 3) ndarray
            Lip vertices in head coordinates (mm).
        head_R : (3, 3) ndarray
        head_t : (3,) ndarray
        nose_head : (3,) ndarray
            Nose mark in head coordinates.
        marks, mark_normals : (16, 3) ndarray
            The lip marks and their unit surface normals (head coordinates).
        occluded : (16,) bool ndarray
            Marks the teeth or the tongue hide this frame (``truth["mouth_occluded"]``): an
            occluder is drawn over each. Marks that a view cannot see for its geometry
            (grazing, behind the lips) need none, and must stay visible in the other view.
        shading : bool
            Set the smooth-shading normals too; false: only the vertices move (where the
            scene is only measured, ``footage_boxes``).
        ink_place : ((16, K, 3) int ndarray, (16, K, 3) ndarray), optional
            The independent subject's ink on these lips (``LipGeometry.ink``), if already
            found (``posed_frames`` finds it for many frames at once); found here if not.
        """
        def world(p):
            return p @ head_R.T + head_t

        # Smooth shading from normals given here, once for both views (pyvista would
        # recompute them in each view's pipeline).
        self.lips.points = world(lips)
        self.skin.points = world(self.geometry.skin(lips))
        if shading:
            self.lips.point_data.active_normals = vertex_normals(
                np.asarray(self.lips.points), self._lip_faces, area_weighted=False)
            self.skin.point_data.active_normals = vertex_normals(
                np.asarray(self.skin.points), self._skin_faces, area_weighted=False)
        nose_head = np.asarray(nose_head, float)
        if not np.array_equal(nose_head, self._nose_head):
            self._nose_head, self._nose_shape = nose_head.copy(), nose_surface(nose_head)
        nose, nose_normals, _, nose_n = self._nose_shape
        centres = np.concatenate([marks, nose_head[None]])
        dot_n = np.concatenate([mark_normals, nose_n[None]])
        r = self.dot_radius_mm
        ink_on_lips = None
        if not self.geometry.surface:
            self.dots.points = world(disc_points(centres, dot_n, r))
            dots_n = np.repeat(dot_n, DOT_SIDES + 1, axis=0)
        else:
            per_dot = 1 + DECAL_RINGS * DOT_SIDES
            if shading:
                # On the lips as rendered (their triangles, which the formula's mark lies
                # off by the grid's sag), centred where they pass nearest the mark.
                ink_on_lips = idx, w = (self.geometry.ink(lips, marks, r)
                                        if ink_place is None else ink_place)
                ink = (lips[idx] * w[..., None]).sum(-2)
                lip_n = np.asarray(self.lips.point_data.active_normals) @ head_R
                ink_n = (lip_n[idx] * w[..., None]).sum(-2)
                ink_n /= np.linalg.norm(ink_n, axis=-1, keepdims=True)
            else:
                # Only measured (``footage_boxes``): the ink, which lies on the lips within a
                # dot's radius of its mark, is left at the marks.
                ink = np.repeat(marks[:, None], per_dot, axis=1)
                ink_n = np.repeat(mark_normals[:, None], per_dot, axis=1)
            ink = ink + DECAL_LIFT_MM * ink_n
            nose_disc = disc_points(nose_head[None], nose_n[None], r)
            self.dots.points = world(np.concatenate([ink.reshape(-1, 3), nose_disc]))
            dots_n = np.concatenate([ink_n.reshape(-1, 3),
                                     np.repeat(nose_n[None], DOT_SIDES + 1, axis=0)])
        self.nose.points = world(nose)
        if shading:
            self.nose.point_data.active_normals = nose_normals @ head_R.T
        self.cavity.points = world(self.geometry.mouth(lips))
        occ_r = float(self.cfg["occluder_radius_mm"])
        cen = np.where(occluded[:, None],
                       centres[:N_LIP_MARKS] + mark_normals * occ_r * 0.55,
                       np.array(PARKED_MM))
        self.occluders.points = world((cen[:, None] + occ_r * self.occ_template[None])
                                      .reshape(-1, 3))
        if shading:
            self.occluders.point_data.active_normals = self.occ_normals @ head_R.T
        self.occluders_in_use = np.repeat(occluded, len(self.occ_template))
        if shading:
            self._shade(dots_n @ head_R.T, ink_on_lips)

    def _shade(self, dot_normals, ink_on_lips=None):
        """Each vertex's share of its light that the shadows leave it (``shade``), for the
        posed surfaces and the ink dots lying on them (their own material); with
        ``ink_on_lips`` (``LipGeometry.ink``: the lip marks' ink as vertices and weights of
        the lips' triangles, the nose's dot after it), the ink sees what the lips see."""
        parts = (self.lips, self.skin, self.nose)
        points = [np.asarray(p.points, float) for p in parts]
        normals = np.concatenate([np.asarray(p.point_data.active_normals, float)
                                  for p in parts] + [dot_normals])
        dots = np.asarray(self.dots.points, float)
        n = sum(len(p) for p in points)
        if ink_on_lips is None:
            seen = self.shadows.visibility(points, np.concatenate(points + [dots]), normals)
        else:
            # The ink lies on the lips: it sees of each light what the lips see there (the
            # same blend of the same vertices), and only the nose's dot is a receiver.
            idx, w = ink_on_lips
            n_ink = idx.shape[0] * idx.shape[1]
            receivers = np.concatenate(points + [dots[n_ink:]])
            keep = np.r_[0:n, n + n_ink:len(normals)]
            seen = self.shadows.visibility(points, receivers, normals[keep])
            on_lips = (seen[:, idx] * w).sum(-1).reshape(len(seen), -1)
            seen = np.concatenate([seen[:, :n], on_lips, seen[:, n:]], axis=1)
        skin = self.shadows.shading(normals[:n], seen[:, :n], **MATERIAL)
        for part, f in zip(parts, np.split(skin, np.cumsum([len(p) for p in points[:-1]])),
                           strict=True):
            part.point_data["shade"] = np.rint(np.repeat(255.0 * f[:, None], 3, axis=1)
                                               ).astype(np.uint8)
        ink = self.shadows.shading(normals[n:], seen[:, n:], **DOT_MATERIAL)
        self.dots.point_data["shade"] = np.rint(ink[:, None] * INK_RGB).astype(np.uint8)


def scene_points(scene):
    """Every vertex the scene shows as posed (parked occluders left out), (M, 3) world mm."""
    return np.concatenate([np.asarray(m.points) for m in (
        scene.lips, scene.skin, scene.nose, scene.cavity, scene.dots)]
        + [np.asarray(scene.occluders.points)[scene.occluders_in_use]])


def footage_boxes(truth, geometry, scene, camera, mirror):
    """One box size per view for the clip and each frame's boxes: the face's projection in
    each view.

    Outside them a frame is the bare wall (the scene casts no shadows), so rendering only the
    boxes gives the frame a full-image render gives, at a fraction of the pixels.

    Returns
    -------
    sizes : ((2,), (2,)) tuple of int pairs
    boxes : list of ((u, v), (u, v))
        As ``board_boxes``.
    """
    points = []
    for f in range(len(truth["head_R"])):
        lips = geometry.lips(f)
        scene.set_pose(lips, truth["head_R"][f], truth["head_t"][f], truth["nose_head"],
                       *geometry.marks(f, lips), truth["mouth_occluded"][f, :N_LIP_MARKS, 0],
                       shading=False)
        points.append(scene_points(scene))
    return board_boxes(camera, mirror, points)


def _footage_renderer(truth, camera, mirror, cfg, marker_nodes, seed, boxed):
    """The clip's scene, its renderer and each frame's boxes (None for the whole image), as
    ``render_footage`` renders them."""
    geometry = LipGeometry(truth, marker_nodes)
    scene = SpeakerScene(cfg, geometry, seed)
    boxed = geometry.anatomical if boxed is None else boxed
    sizes, boxes = footage_boxes(truth, geometry, scene, camera, mirror) if boxed else (None, None)
    renderer = TwoViewRenderer(camera, mirror, scene.actors(), cfg,
                               multi_samples=cfg["footage_multi_samples"], box_sizes=sizes)
    return geometry, scene, renderer, boxes


def posed_frames(scene, geometry, truth, frames):
    """Pose ``scene`` at each of ``frames`` in turn, yielding the frame's index once posed.

    The independent subject's ink is placed on the lips of all the frames at once
    (``LipGeometry.ink`` over a frame axis: the same numbers; 5 ms a frame against 7 one
    frame at a time, the rest being the decal's bisection itself).
    """
    frames = list(frames)
    ink = [None] * len(frames)
    if geometry.surface and frames:
        lips = np.stack([geometry.lips(f) for f in frames])
        marks = np.stack([geometry.marks(f, lips[k])[0] for k, f in enumerate(frames)])
        idx, w = geometry.ink(lips, marks, scene.dot_radius_mm)
        ink = list(zip(idx, w, strict=True))
    for f, place in zip(frames, ink, strict=True):
        lips = geometry.lips(f)
        scene.set_pose(lips, truth["head_R"][f], truth["head_t"][f], truth["nose_head"],
                       *geometry.marks(f, lips), truth["mouth_occluded"][f, :N_LIP_MARKS, 0],
                       ink_place=place)
        yield f


def render_footage(truth, camera, mirror, cfg, marker_nodes, seed, frames=None, boxed=None):
    """Render, degrade and yield the clip's frames.

    Parameters
    ----------
    truth : dict
        From ``lipphys.synth.speaker.simulate`` (``head_nodes``, ``head_R``, ``head_t``,
        ``nose_head``, ``mouth_occluded``).
    camera, mirror : Camera, Mirror
    cfg : dict
        The ``render`` section of the config.
    marker_nodes : (16,) ndarray of int
    seed : int
        Top-level seed; frame f's noise comes from its own stream, so any split of the
        frames over processes gives the same bytes.
    frames : iterable of int, optional
        Which frames (default all).
    boxed : bool, optional
        Render only a box around the face in each view (``footage_boxes``; the boxes come
        from the whole clip, so any split of the frames renders the same pixels); false: the
        whole image. Default: boxes for the bounded anatomical face; the whole image for the
        skin ring, whose box covers most of the frame (measured: no faster).

    Yields
    ------
    (H, W, 3) uint8 ndarray
    """
    geometry, scene, renderer, boxes = _footage_renderer(truth, camera, mirror, cfg,
                                                         marker_nodes, seed, boxed)
    n = len(truth["head_R"])
    try:
        for f in posed_frames(scene, geometry, truth, range(n) if frames is None else frames):
            box = boxes[f] if boxes is not None else None
            regions = renderer.regions(box)
            background = (renderer.blurred_background(cfg["blur_sigma_px"])
                          if regions is not None and cfg["blur_sigma_px"] > 0 else None)
            yield degrade(renderer.render(box), cfg["blur_sigma_px"], cfg["noise_sigma"],
                          stage_rng(seed, f"render-frame-{f}"), regions, background)
    finally:
        renderer.close()


#: Grey level of the frame without ink below which a pixel's ink coverage is not measured
#: (``ink_coverage``): the open mouth, where the ratio is noise; no ink lies there.
COVERAGE_MIN_GREY = 4.0


def ink_coverage(truth, camera, mirror, cfg, marker_nodes, seed, frames):
    """Yield, for each frame, what share of each pixel the ink dots cover as the camera sees
    them: the frame as the footage renders it (same scene, windows and multisampling, no
    blur or noise) once without the ink and once with it black and without highlights, and
    one less the ratio of the two, (H, W) float32 in [0, 1]. Where the lips hide part of a
    dot, that part covers nothing; a dot's edge pixels cover part. For scoring only: where
    the ink is *seen* (``lipphys.evaluate.ink``), which on curved lips is not where its
    mark projects.

    Parameters as ``render_footage``; ``frames`` : iterable of int.
    """
    geometry, scene, renderer, boxes = _footage_renderer(truth, camera, mirror, cfg,
                                                         marker_nodes, seed, None)
    ink = renderer.actors_of(scene.dots)
    specular = [a.GetProperty().GetSpecular() for a in ink]
    try:
        for f in posed_frames(scene, geometry, truth, frames):
            box = boxes[f] if boxes is not None else None
            for a in ink:
                a.SetVisibility(False)
            # In the JPEG's own grey (BT.601 luma), in which the tracker sees the ink.
            bare = cv2.cvtColor(renderer.render(box), cv2.COLOR_RGB2GRAY)
            scene.dots.point_data["shade"] = np.zeros((scene.dots.n_points, 3), np.uint8)
            for a in ink:
                a.SetVisibility(True)
                a.GetProperty().SetSpecular(0.0)
            inked = cv2.cvtColor(renderer.render(box), cv2.COLOR_RGB2GRAY)
            for a, s in zip(ink, specular, strict=True):
                a.GetProperty().SetSpecular(s)
            lit = bare > COVERAGE_MIN_GREY
            cover = np.zeros(bare.shape, np.float32)
            cover[lit] = np.clip(1.0 - inked[lit] / bare[lit], 0.0, 1.0)
            yield cover
    finally:
        renderer.close()


def board_boxes(camera, mirror, world_points, pad_px=4):
    """Image boxes that hold the whole target in each view, one pair per pose, each view's
    of one size for every pose (a render window keeps its size).

    Parameters
    ----------
    camera, mirror : Camera, Mirror
    world_points : (P, M, 3) ndarray, or P arrays of shape (M_p, 3)
        The target's mesh vertices (margin included) at each pose.
    pad_px : int
        Free pixels around the target.

    Returns
    -------
    sizes : ((2,), (2,)) tuple of int pairs
        (width, height) of the direct and of the mirror box.
    boxes : list of ((u, v), (u, v))
        Top-left pixel of the direct box (frame) and the mirror box (flipped mirror image).
    """
    W, H = camera.size
    views = (camera, flipped_virtual_camera(camera, mirror))
    uv = [[cam.project(points)[0] for cam in views] for points in world_points]
    # Column by column: numpy reduces an (M, 2) array along its first axis 30 times slower.
    lo = np.floor([[[p[:, 0].min(), p[:, 1].min()] for p in pose] for pose in uv]) - pad_px
    hi = np.ceil([[[p[:, 0].max(), p[:, 1].max()] for p in pose] for pose in uv]) + pad_px + 1
    # The mirror's face is farther away and smaller: its own size saves window pixels.
    size = np.minimum((hi - lo).max(axis=0), [W, H]).astype(int)  # (2 views, 2)
    corner = np.clip(np.round(0.5 * (lo + hi) - 0.5 * size), 0, np.array([W, H]) - size)
    boxes = [tuple(tuple(int(c) for c in view) for view in pose) for pose in corner]
    return tuple((int(w), int(h)) for w, h in size), boxes


def render_calibration(camera, mirror, poses, board, cfg, seed, which=None):
    """Render the calibration target at each pose, through the same camera and mirror.

    Only boxes around the target are rendered (the rest of the frame is the bare wall), at
    ``cfg["calibration_supersample"]`` samples per pixel along each axis: the corner
    detector's sub-pixel accuracy, which sets the focal length and so every triangulated
    depth, needs pixels that integrate the edges rather than alias them.

    Parameters
    ----------
    camera, mirror : Camera, Mirror
    poses : (P, 4, 4) ndarray
        Board-to-world transforms.
    board : tuple
        From ``checkerboard``.
    cfg : dict
        The ``render`` section of the config.
    seed : int
    which : sequence of int, optional
        The poses to render (default all): each image is the same whichever others are
        rendered with it (the windows' size and the noise do not depend on them).

    Returns
    -------
    list of (H, W, 3) uint8 ndarray
        One per pose rendered.
    """
    pts, faces, colours, _ = board
    which = range(len(poses)) if which is None else [int(p) for p in which]
    world = np.einsum("pij,mj->pmi", poses[:, :3, :3], pts) + poses[:, None, :3, 3]
    sizes, boxes = board_boxes(camera, mirror, world)
    poly = mesh.to_polydata(pts, faces)
    poly.cell_data["rgb"] = colours
    renderer = TwoViewRenderer(camera, mirror, [(poly, dict(scalars="rgb", rgb=True,
                                                            ambient=0.55, diffuse=0.5,
                                                            specular=0.0))], cfg,
                               supersample=cfg["calibration_supersample"],
                               multi_samples=cfg["calibration_multi_samples"], box_sizes=sizes)
    out = []
    try:
        for p in which:
            poly.points = world[p]
            out.append(degrade(renderer.render(boxes[p]), cfg["blur_sigma_px"],
                               cfg["noise_sigma"], stage_rng(seed, f"render-calibration-{p}")))
    finally:
        renderer.close()
    return out


def blur_margin_px(sigma_px):
    """Pixels around a changed region that a Gaussian blur of ``sigma_px`` changes too (the
    radius of OpenCV's kernel for ``ksize=(0, 0)`` on float images, plus one)."""
    return int(round(4.0 * sigma_px)) + 1


def blur(image, sigma_px, regions=None, background=None):
    """Gaussian optical blur of the whole image, or only where it differs from a background.

    Parameters
    ----------
    image : (H, W, 3) float32 ndarray
    sigma_px : float
    regions : list of (u, v, w, h), optional
        Boxes outside which ``image`` equals the unblurred background.
    background : (H, W, 3) float32 ndarray, optional
        That background, blurred with ``sigma_px`` (required with ``regions``).

    Returns
    -------
    (H, W, 3) float32 ndarray
        Equal to blurring the whole image: each region, grown by the kernel's reach, is blurred
        from a crop grown by as much again, so that no pixel kept sees the crop's border.
    """
    if regions is None:
        return cv2.GaussianBlur(image, (0, 0), sigma_px)
    H, W = image.shape[:2]
    m = blur_margin_px(sigma_px)
    out = background.copy()
    for u, v, w, h in regions:
        a, b, c, d = max(u - m, 0), min(u + w + m, W), max(v - m, 0), min(v + h + m, H)
        A, B, C, D = max(a - m, 0), min(b + m, W), max(c - m, 0), min(d + m, H)
        crop = cv2.GaussianBlur(image[C:D, A:B], (0, 0), sigma_px)
        out[c:d, a:b] = crop[c - C:d - C, a - A:b - A]
    return out


def degrade(image, blur_sigma_px, noise_sigma, rng, regions=None, background=None):
    """Mild optical blur, sensor noise and 8-bit quantization.

    Parameters
    ----------
    image : (H, W, 3) float ndarray, 0..255
    blur_sigma_px : float
        Gaussian blur (0 = off).
    noise_sigma : float
        Sensor noise in 8-bit levels (0 = off).
    rng : numpy.random.Generator
    regions, background : optional
        Where the image differs from a static background, and that background blurred
        (``blur``): only the regions are blurred again.

    Returns
    -------
    (H, W, 3) uint8 ndarray
    """
    img = np.asarray(image, dtype=np.float32)
    if blur_sigma_px > 0:
        img = blur(img, blur_sigma_px, regions, background)
    if noise_sigma <= 0:
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)
    # One pass: image + sigma * noise, rounded half to even and saturated to 0..255 (what
    # np.clip(np.rint(.)) gives, at a fifth of the time).
    return cv2.addWeighted(img, 1.0, sensor_noise(rng, img.shape), float(noise_sigma), 0.0,
                           dtype=cv2.CV_8U)


def sensor_noise(rng, shape):
    """Standard normal sensor noise, from OpenCV's generator (``cv2.randn``) seeded by ``rng``.

    A third of the time of ``rng.standard_normal`` for a frame, and of a table look-up
    beside the renderer, whose framebuffers keep any table out of the cache.

    Parameters
    ----------
    rng : numpy.random.Generator
        Supplies the seed (OpenCV's generator of this thread is reseeded by each call).
    shape : tuple of int

    Returns
    -------
    ndarray of float32, ``shape``
    """
    out = np.empty(shape, np.float32)
    cv2.setRNGSeed(int(rng.integers(2 ** 31)))
    # One channel: OpenCV takes a scalar mean and deviation for the first channel only.
    cv2.randn(out.reshape(1, -1), 0.0, 1.0)
    return out
