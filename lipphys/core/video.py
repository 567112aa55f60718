"""Video and frame I/O shared by filming, tracking and the figures: the Motion-JPEG writer,
the reader, and the split of a two-view frame into its direct and flipped mirror views."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np


def encode_frames(frames, quality, threads=1):
    """Each RGB frame as the bytes of a baseline JPEG image (OpenCV's ``imencode``).

    Parameters
    ----------
    frames : iterable of (H, W, 3) uint8 RGB
        All of one size.
    quality : int
        JPEG quality 1..100.
    threads : int
        Frames encoded at once (OpenCV's encoder releases the GIL); the bytes do not depend
        on it.

    Returns
    -------
    list of (N,) uint8 ndarray

    Raises
    ------
    ValueError
        If the frames are not all (H, W, 3) uint8 of one size.
    """
    frames = list(frames)
    shapes = {(f.shape, f.dtype) for f in frames}
    if len(shapes) > 1 or any(len(shape) != 3 or shape[2] != 3 or dtype != np.uint8
                              for shape, dtype in shapes):
        raise ValueError(f"frames to encode must be (H, W, 3) uint8 of one size, got "
                         f"{sorted(str(sh) + ' ' + str(dt) for sh, dt in shapes)}")
    params = [cv2.IMWRITE_JPEG_QUALITY, int(quality)]

    def encode(frame):
        ok, data = cv2.imencode(".jpg", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR), params)
        if not ok:
            raise OSError("OpenCV could not encode a frame as JPEG")
        return data.reshape(-1)

    if threads <= 1:
        return [encode(f) for f in frames]
    with ThreadPoolExecutor(int(threads)) as pool:
        return list(pool.map(encode, frames))


def write_packets(path, packets, size, fps):
    """Write JPEG images (``encode_frames``) as the frames of a Motion-JPEG AVI, byte for
    byte (FFmpeg's muxer through OpenCV, ``VIDEOWRITER_PROP_RAW_VIDEO``).

    Parameters
    ----------
    path : str
    packets : sequence of (N,) uint8 ndarray
    size : (2,) tuple of int
        (width, height) of the frames.
    fps : float

    Returns
    -------
    int
        Frames written.
    """
    writer = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"MJPG"), fps,
                             tuple(int(s) for s in size),
                             [cv2.VIDEOWRITER_PROP_RAW_VIDEO, 1,
                              cv2.VIDEOWRITER_PROP_KEY_INTERVAL, 1])
    if not writer.isOpened():
        raise OSError(f"{path}: OpenCV's FFmpeg backend cannot open a Motion-JPEG writer")
    try:
        for data in packets:
            writer.write(np.asarray(data, np.uint8).reshape(1, -1))
    finally:
        writer.release()
    return len(packets)


def write_video(path, frames, fps, quality, threads=1):
    """Write RGB frames as Motion-JPEG in AVI (lossy; OpenCV and ordinary players open it):
    each frame a baseline JPEG image (``encode_frames``), written as it is
    (``write_packets``).

    Parameters
    ----------
    path : str
    frames : iterable of (H, W, 3) uint8 RGB
    fps : float
    quality : int
        JPEG quality 1..100.
    threads : int
        Frames encoded at once.

    Returns
    -------
    int
        Frames written.
    """
    frames = list(frames)
    packets = encode_frames(frames, quality, threads)
    if not packets:
        return 0
    H, W = frames[0].shape[:2]
    return write_packets(path, packets, (W, H), fps)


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
    packets = None if color else jpeg_packets(path)
    if packets is not None:
        count, have = len(packets), set(range(len(packets)))
    else:
        frames, count = _read_decoded(path, wanted, color)
        have = frames.keys()
    if count == 0:
        raise ValueError(f"{path}: no frames could be decoded")
    if n_frames is not None and count < n_frames:
        raise ValueError(f"{path}: has {count} frames, the config says {n_frames}")
    if keep is not None:
        missing = sorted(wanted - have)
        if missing:
            raise ValueError(f"{path}: has no frames {missing[:5]} ({count} frames)")
        order = [int(k) for k in keep]
    else:
        order = range(count if n_frames is None else n_frames)
    if packets is not None:
        return decode_luma(packets, order, path)
    return np.stack([frames[k] for k in order])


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


def jpeg_packets(path):
    """The compressed bytes of each frame of a Motion-JPEG video (OpenCV's raw stream,
    ``CAP_PROP_FORMAT = -1``), a list of (N,) uint8 arrays; None where the stream is not
    JPEG frames (another codec, or a backend without raw reading)."""
    cap = _open(path)
    try:
        if not cap.set(cv2.CAP_PROP_FORMAT, -1):
            return None
        packets = []
        while True:
            ok, packet = cap.read()
            if not ok:
                return packets
            data = np.asarray(packet).reshape(-1)
            if data.dtype != np.uint8 or data.size < 4 or data[0] != 0xFF or data[1] != 0xD8:
                return None  # not the bytes of a JPEG image
            packets.append(data.copy())
    finally:
        cap.release()


def decode_luma(packets, order, path=""):
    """The luma of the JPEG images ``packets[k]`` for ``k`` in ``order``, (len(order), H, W)
    uint8.

    Each image is decoded straight into its slot of the output, which is allocated once:
    stacking decoded frames would first hold them all and then write a second clip's worth
    of fresh memory (the footage's 150 frames: 0.215 s against 0.14 s).

    Raises
    ------
    ValueError
        If an image cannot be decoded or is not the size of the first.
    """
    order = list(order)
    out = None
    for i, k in enumerate(order):
        grey = cv2.imdecode(packets[k], cv2.IMREAD_GRAYSCALE)
        if grey is None:
            raise ValueError(f"{path}: frame {k} is not a readable JPEG image")
        if out is None:
            out = np.empty((len(order), *grey.shape), np.uint8)
        if grey.shape != out.shape[1:]:
            raise ValueError(f"{path}: frame {k} is {grey.shape[1]}x{grey.shape[0]}, "
                             f"frame {order[0]} {out.shape[2]}x{out.shape[1]}")
        out[i] = grey
    return out if out is not None else np.empty((0, 0, 0), np.uint8)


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
