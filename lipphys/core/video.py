"""Video and frame I/O shared by filming, tracking and the figures: the Motion-JPEG writer,
the reader, and the split of a two-view frame into its direct and flipped mirror views."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def write_video(path, frames, fps, quality):
    """Write RGB frames as Motion-JPEG in AVI (lossy; OpenCV and ordinary players open it).

    Parameters
    ----------
    path : str
    frames : iterable of (H, W, 3) uint8 RGB
    fps : float
    quality : int
        JPEG quality 1..100.
    """
    writer = None
    n = 0
    for frame in frames:
        if writer is None:
            H, W = frame.shape[:2]
            writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (W, H))
            if not writer.isOpened():
                raise OSError(f"{path}: OpenCV cannot open a Motion-JPEG writer")
            writer.set(cv2.VIDEOWRITER_PROP_QUALITY, int(quality))
        writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        n += 1
    if writer is not None:
        writer.release()
    return n


def read_video(path, n_frames=None, color=False, keep=None):
    """All frames of a video as grey (T, H, W) uint8 (or RGB (T, H, W, 3) with ``color``),
    with clear errors; with ``keep`` (frame ids) only those frames, in that order.

    Grey frames of a Motion-JPEG video are the JPEG's own luma, decoded from each frame's
    compressed bytes (``cv2.imdecode``, ``IMREAD_GRAYSCALE``): eight times faster than
    decoding colour and converting it, and without the round trip through RGB (which moves
    grey levels by about one on average). Any other video is decoded and converted.

    Raises
    ------
    ValueError
        If the file cannot be opened or has fewer frames than ``n_frames``.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: video file does not exist")
    wanted = None if keep is None else set(int(k) for k in keep)
    frames = count = None
    if not color:
        frames, count = _read_jpeg_luma(path, wanted)
    if frames is None:
        frames, count = _read_decoded(path, wanted, color)
    if count == 0:
        raise ValueError(f"{path}: no frames could be decoded")
    if n_frames is not None and count < n_frames:
        raise ValueError(f"{path}: has {count} frames, the config says {n_frames}")
    if keep is not None:
        missing = sorted(wanted - frames.keys())
        if missing:
            raise ValueError(f"{path}: has no frames {missing[:5]} ({count} frames)")
        return np.stack([frames[int(k)] for k in keep])
    last = count if n_frames is None else n_frames
    return np.stack([frames[k] for k in range(last)])


def _open(path):
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise ValueError(f"{path}: OpenCV cannot open this video")
    return cap


def _read_decoded(path, wanted, color):
    """Frames decoded by OpenCV and converted (to RGB or grey): ({index: image}, count)."""
    cap = _open(path)
    frames, count = {}, 0
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        if wanted is None or count in wanted:  # convert (and hold) only what is asked for
            frames[count] = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB if color
                                         else cv2.COLOR_BGR2GRAY)
        count += 1
    cap.release()
    return frames, count


def _read_jpeg_luma(path, wanted):
    """The luma of a Motion-JPEG video's frames from their compressed bytes (OpenCV's raw
    stream, ``CAP_PROP_FORMAT = -1``): ({index: image}, count), or (None, None) where the
    stream is not JPEG frames (another codec, or a backend without raw reading)."""
    cap = _open(path)
    try:
        if not cap.set(cv2.CAP_PROP_FORMAT, -1):
            return None, None
        frames, count = {}, 0
        while True:
            ok, packet = cap.read()
            if not ok:
                break
            data = np.asarray(packet).reshape(-1)
            if data.dtype != np.uint8 or data.size < 4 or data[0] != 0xFF or data[1] != 0xD8:
                return None, None  # not the bytes of a JPEG image
            if wanted is None or count in wanted:
                grey = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE)
                if grey is None:
                    raise ValueError(f"{path}: frame {count} is not a readable JPEG image")
                frames[count] = grey
            count += 1
        return frames, count
    finally:
        cap.release()


def split_views(frame, split, fill="mean"):
    """The direct and the flipped mirror view of one two-view frame.

    Columns ``< split`` hold the mirror view (as the camera sees it, flipped); flipping them
    back (``u_f = W - 1 - u``) gives the ordinary image of the flipped virtual camera.

    Parameters
    ----------
    frame : (H, W) ndarray
        A grey frame, in the dtype the caller works in.
    split : int
        First column of the direct view.
    fill : "mean" or number
        What replaces the other view's half in each image: the mean of the view's own half
        (so that the filled part neither matches a template nor looks like ink), or a fixed
        grey level.

    Returns
    -------
    direct, mirror_flipped : (H, W) ndarray
        Same dtype as ``frame``; the direct view in frame pixels.
    """
    return split_view(frame, split, 0, fill), split_view(frame, split, 1, fill)


def split_view(frame, split, view, fill="mean"):
    """One view of ``split_views``: 0 the direct view, 1 the flipped mirror view."""
    out = frame.copy()
    own, other = (np.s_[:, split:], np.s_[:, :split]) if view == 0 else \
        (np.s_[:, :split], np.s_[:, split:])
    out[other] = frame[own].mean() if isinstance(fill, str) and fill == "mean" else fill
    return out if view == 0 else np.ascontiguousarray(out[:, ::-1])
