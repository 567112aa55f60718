"""The ``render`` and ``calibration_images`` rules' library calls: check the rig, render the
footage in worker processes, write the video, the contact sheet and the true scene; render
the calibration session."""

from __future__ import annotations

import logging
import mmap
import os
import time
from pathlib import Path

import cv2
import numpy as np

from lipphys.core.geometry import flipped_virtual_camera
from lipphys.core.io import save_json
from lipphys.core.procs import worker_pool
from lipphys.core.rng import stage_rng
from lipphys.core.video import write_video
from lipphys.synth.occlusion import check_footage
from lipphys.synth.render import render_calibration, render_footage
from lipphys.synth.scene import board_poses, build_rig
from lipphys.synth.surfaces import checkerboard

log = logging.getLogger("lipphys")
#: Frames shown on the contact sheet, spread evenly over the clip.
SHEET_FRAMES = 10


def contact_sheet(frames, columns=5, width=1600):
    """A grid of downscaled frames with their indices, (H', W', 3) uint8.

    Parameters
    ----------
    frames : list of (int, (H, W, 3) uint8)
    """
    idx, imgs = zip(*frames, strict=True)
    h, w = imgs[0].shape[:2]
    tw = width // columns
    th = int(round(h * tw / w))
    rows = -(-len(imgs) // columns)
    sheet = np.full((rows * th, columns * tw, 3), 255, np.uint8)
    for n, (i, img) in enumerate(zip(idx, imgs, strict=True)):
        small = cv2.resize(img, (tw, th), interpolation=cv2.INTER_AREA)
        cv2.putText(small, f"frame {i}", (6, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55,
                    (255, 255, 255), 1, cv2.LINE_AA)
        r, c = divmod(n, columns)
        sheet[r * th:(r + 1) * th, c * tw:(c + 1) * tw] = small
    return sheet


#: The clip's frames, (T, H, W, 3) uint8 over a shared anonymous mapping: forked workers
#: inherit it and write their frames into it (sending 150 frames back through pipes took a
#: second of the render's ten).
_frames = None


def _render_chunk(args):
    truth, rig_cfg, cfg, marker_nodes, seed, frames, threads = args
    # Mesa's software rasterizer: one thread per worker process when the workers share the
    # cores (set before this process creates its GL context).
    os.environ["LP_NUM_THREADS"] = str(threads)
    camera, mirror = build_rig(rig_cfg)
    for f, image in zip(frames, render_footage(truth, camera, mirror, cfg, marker_nodes, seed,
                                               frames), strict=True):
        _frames[f] = image
    return len(frames)


def render_frames(truth, marker_nodes, rig_cfg, cfg, seed, workers=1):
    """Render every frame of the clip in ``workers`` forked processes (contiguous chunks).

    Each frame's noise has its own random stream, so the bytes do not depend on ``workers``.

    Returns
    -------
    (T, H, W, 3) uint8 ndarray
    """
    # Imported once here, not again in every worker (a second each: it loads matplotlib);
    # importing creates no GL context.
    import pyvista.plotting  # noqa: F401

    global _frames
    n = len(truth["head_R"])
    W, H = (int(s) for s in rig_cfg["image_size"])
    _frames = np.frombuffer(mmap.mmap(-1, n * H * W * 3), np.uint8).reshape(n, H, W, 3)
    chunks = [c.tolist() for c in np.array_split(np.arange(n), max(1, int(workers)))]
    per_worker = max(1, (os.cpu_count() or 1) // len(chunks))
    jobs = [(truth, rig_cfg, cfg, marker_nodes, seed, c, per_worker) for c in chunks]
    try:
        if len(jobs) > 1:
            # fork: the parent holds no GL context yet, the workers inherit the frame
            # buffer, and spawn would re-run the rule script.
            with worker_pool(len(jobs)) as pool:
                pool.map(_render_chunk, jobs)
        else:
            _render_chunk(jobs[0])
        return _frames
    finally:
        _frames = None


def calibration_poses(camera, mirror, rig_cfg, calib_cfg, seed):
    """The target's board-to-world poses for the calibration session, (P, 4, 4), and the
    board (``checkerboard``): drawn from the seed's own stream, so the footage's scene and
    the calibration images agree on them."""
    board = checkerboard(calib_cfg["inner_corners"], calib_cfg["square_mm"])
    poses = board_poses(camera, mirror, board[0], calib_cfg["n_poses"], calib_cfg["tilt_deg"],
                        calib_cfg["shift_mm"], rig_cfg["look_at_mm"],
                        stage_rng(seed, "calibration-poses"))
    return poses, board


def film(truth, marker_nodes, rig_cfg, cfg, calib_cfg, fps, seed, video, sheet, scene_json,
         workers=1):
    """Check the rig, then render and write what the ``render`` rule makes: the footage, its
    contact sheet and the true scene (cameras, mirror and the calibration target's poses).

    Parameters
    ----------
    truth : dict
        Contents of ``synth/truth.npz``.
    marker_nodes : (16,) ndarray of int
    rig_cfg, cfg, calib_cfg : dict
        The ``rig``, ``render`` and ``calibration`` sections of the config.
    fps : float
    seed : int
    video, sheet, scene_json : str
        Output paths.
    workers : int
        Processes rendering the footage (``render_frames``).
    """
    camera, mirror = build_rig(rig_cfg)
    check_footage(truth, camera, mirror, marker_nodes)
    poses, _ = calibration_poses(camera, mirror, rig_cfg, calib_cfg, seed)
    t0 = time.perf_counter()
    frames = render_frames(truth, marker_nodes, rig_cfg, cfg, seed, workers)
    n = len(frames)
    log.info("rendered %d frames in %.1f s", n, time.perf_counter() - t0)
    write_video(video, frames, fps, cfg["video_quality"], threads=workers)
    picks = np.linspace(0, n - 1, SHEET_FRAMES).round().astype(int)
    cv2.imwrite(str(sheet), cv2.cvtColor(contact_sheet([(i, frames[i]) for i in picks]),
                                         cv2.COLOR_RGB2BGR))
    save_json(scene_json, {
        "camera": camera.to_dict(),
        "virtual_camera_flipped": flipped_virtual_camera(camera, mirror).to_dict(),
        "mirror": mirror.to_dict(),
        "board_to_world": poses,
        "board": {"inner_corners": list(calib_cfg["inner_corners"]),
                  "square_mm": calib_cfg["square_mm"]},
        "frames": n, "fps": fps,
    })


def film_calibration(rig_cfg, cfg, calib_cfg, seed, calibration_dir, threads=1):
    """Render and write the calibration session the ``calibration_images`` rule makes: the
    target at each pose (``calibration_poses``) through the same rig, ``target_NN.png``.

    It depends on the rig, the render settings, the calibration session and the seed only,
    not on the speaker: study points that differ in the speaker alone share it. With
    ``threads`` > 1 the poses are shared out among as many forked workers, each writing its
    own images (the same bytes as one process).
    """
    t0 = time.perf_counter()
    out = Path(calibration_dir)
    out.mkdir(parents=True, exist_ok=True)
    n_poses = calib_cfg["n_poses"]
    jobs = [(rig_cfg, cfg, calib_cfg, seed, str(out), chunk.tolist())
            for chunk in np.array_split(np.arange(n_poses), max(1, min(int(threads), n_poses)))]
    if len(jobs) > 1:
        # fork: the parent holds no GL context (each worker makes its own).
        with worker_pool(len(jobs)) as pool:
            pool.map(_film_calibration_chunk, jobs)
    else:
        _film_calibration_chunk(jobs[0])
    log.info("rendered %d calibration images in %.1f s", n_poses, time.perf_counter() - t0)


def _film_calibration_chunk(args):
    """Render and write the calibration images of some of the poses."""
    rig_cfg, cfg, calib_cfg, seed, out, which = args
    # Mesa's software rasterizer: one thread per process (set before this process's first GL
    # context).
    os.environ["LP_NUM_THREADS"] = "1"
    camera, mirror = build_rig(rig_cfg)
    poses, board = calibration_poses(camera, mirror, rig_cfg, calib_cfg, seed)
    images = render_calibration(camera, mirror, poses, board, cfg, seed, which)
    for p, img in zip(which, images, strict=True):
        cv2.imwrite(str(Path(out) / f"target_{p:02d}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
