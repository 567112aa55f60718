"""Benchmark of the render stage: 150 frames of two-view footage, per kind of world, and the
calibration images.

For each world (``speaker.face`` ring or anatomical, ``speaker.subject`` model or surface) it
renders the clip with the repo's config on all cores (``lipphys.synth.film.render_frames``)
three times (the anatomical worlds also without the footage's multisampling), and reports
each run's wall time, their median, and the window the footage is rendered in (whole images,
or the
boxes around the face's projection, ``lipphys.synth.render.footage_boxes``); then the
calibration images once (``render_calibration``), the whole ``film`` of the configured
world (footage, video, sheet, scene) and its ``film_calibration`` (the
``calibration_images`` rule), and last what the rasterizer's multisampling costs as the
triangles get smaller (``multisampling_cost``). Writes ``results/bench/render.json``.
Target (issue 12): 150 frames in at most 10 s on the 2-core project machine.

    python benchmarks/bench_render.py
"""

from __future__ import annotations

import copy
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from lipphys.core.rng import stage_rng
from lipphys.model import mesh
from lipphys.synth.film import film, film_calibration, render_frames
from lipphys.synth.occlusion import filmed_performance
from lipphys.synth.render import (
    SpeakerScene,
    footage_boxes,
    render_calibration,
    rendered_pixels,
)
from lipphys.synth.scene import board_poses, build_rig
from lipphys.synth.surfaces import LipGeometry, checkerboard

#: Runs per world: this machine's wall times spread by 15-50 % from run to run.
REPEATS = 3
#: (face, subject, footage multisampling): None keeps the config's; the anatomical worlds
#: also without it (the speed it would give, which the footage's accuracy pays for).
WORLDS = [("ring", "model", None), ("anatomical", "model", None), ("ring", "surface", None),
          ("anatomical", "surface", None), ("anatomical", "model", 0),
          ("anatomical", "surface", 0)]


def _window(truth, m, cfg):
    geometry = LipGeometry(truth, m.markers)
    if not geometry.anatomical:
        return "whole images"
    cam, mirror = build_rig(cfg["rig"])
    sizes, _ = footage_boxes(truth, geometry, SpeakerScene(cfg["render"], geometry), cam,
                             mirror)
    return "boxes " + ", ".join(f"{w} x {h}" for w, h in sizes)


def multisampling_cost(samples, resolutions=(10, 40, 90, 180), repeats=15):
    """What the rasterizer's multisampling costs as the triangles get smaller: one 500 x 500
    window (one rasterizer thread, as each render worker has), a lit plane covering about
    two fifths of it cut into ever more triangles, the median time of a render and its
    read-back (``rendered_pixels``, as the footage is read) with and without ``samples``
    multisamples. Returns {triangles: {"0": ms, str(samples): ms}}."""
    import pyvista as pv

    os.environ["LP_NUM_THREADS"] = "1"
    out = {}
    for res in resolutions:
        plane = pv.Plane(i_size=1.0, j_size=0.6, i_resolution=res,
                         j_resolution=int(0.6 * res)).triangulate()
        row = {}
        for ms in (0, int(samples)):
            pl = pv.Plotter(off_screen=True, window_size=(500, 500), lighting="none")
            pl.render_window.SetMultiSamples(ms)
            pl.render_window.SetSwapBuffers(False)  # as the footage's windows, read back
            pl.add_mesh(plane, color="red", smooth_shading=True, specular=0.25)
            pl.add_light(pv.Light(position=(0, 0, 5), light_type="scene light"))
            pl.camera_position = [(0, 0, 2.2), (0, 0, 0), (0, 1, 0)]
            seconds = []
            for _ in range(3 + repeats):
                plane.points = plane.points  # moved, as every frame's meshes are
                t0 = time.perf_counter()
                pl.ren_win.Render()
                rendered_pixels(pl.ren_win, 500, 500)
                seconds.append(time.perf_counter() - t0)
            pl.close()
            row[str(ms)] = round(1000 * float(np.median(seconds[3:])), 2)
        out[str(plane.n_cells)] = row
        print("multisampling", plane.n_cells, "triangles", row, flush=True)
    return out


def main(out="results/bench/render.json"):
    base = yaml.safe_load(open("config.yaml"))
    m = mesh.build_mesh()
    workers = os.cpu_count() or 1
    result = {"frames": base["speaker"]["n_frames"], "image_size": base["rig"]["image_size"],
              "workers": workers, "worlds": {}}
    for face, subject, samples in WORLDS:
        cfg = copy.deepcopy(base)
        cfg["speaker"].update(face=face, subject=subject)
        if samples is not None:
            cfg["render"]["footage_multi_samples"] = samples
        name = f"{face}/{subject}" + ("" if samples is None else f"/multi_samples={samples}")
        truth = filmed_performance(m.nodes, m.markers, cfg["speaker"], cfg["rig"], cfg["seed"])
        seconds = []
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            render_frames(truth, m.markers, cfg["rig"], cfg["render"], cfg["seed"], workers)
            seconds.append(round(time.perf_counter() - t0, 2))
        result["worlds"][name] = {"frames_s": seconds, "median_s": float(np.median(seconds)),
                                  "footage_multi_samples": cfg["render"]["footage_multi_samples"],
                                  "window": _window(truth, m, cfg)}
        print(name, result["worlds"][name], flush=True)
    cal = base["calibration"]
    cam, mirror = build_rig(base["rig"])
    board = checkerboard(cal["inner_corners"], cal["square_mm"])
    poses = board_poses(cam, mirror, board[0], cal["n_poses"], cal["tilt_deg"],
                        cal["shift_mm"], base["rig"]["look_at_mm"],
                        stage_rng(base["seed"], "calibration-poses"))
    t0 = time.perf_counter()
    render_calibration(cam, mirror, poses, board, base["render"], base["seed"])
    result["calibration_images"] = cal["n_poses"]
    result["calibration_s"] = round(time.perf_counter() - t0, 2)
    truth = filmed_performance(m.nodes, m.markers, base["speaker"], base["rig"], base["seed"])
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        film(truth, m.markers, base["rig"], base["render"], cal, base["speaker"]["fps"],
             base["seed"], video=tmp / "footage.avi", sheet=tmp / "sheet.png",
             scene_json=tmp / "scene.json", workers=workers)
        result["film_configured_s"] = round(time.perf_counter() - t0, 2)
        t0 = time.perf_counter()
        film_calibration(base["rig"], base["render"], cal, base["seed"], tmp / "calibration",
                         threads=workers)
        result["film_calibration_s"] = round(time.perf_counter() - t0, 2)
    # Last: it opens GL contexts in this process, which the forked workers above must not
    # inherit.
    result["multisampling_cost_ms"] = multisampling_cost(base["render"]["footage_multi_samples"])
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
