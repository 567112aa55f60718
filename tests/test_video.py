import cv2
import numpy as np
import pytest

from lipphys.core import video


def test_bad_video_errors(tmp_path):
    bad = tmp_path / "broken.avi"
    bad.write_bytes(b"not a video")
    with pytest.raises(ValueError, match="broken.avi"):
        video.read_video(bad, 150)
    with pytest.raises(ValueError, match="does not exist"):
        video.read_video(tmp_path / "missing.avi", 150)
    from lipphys.core.video import write_video
    frames = [np.zeros((32, 32, 3), np.uint8)] * 5
    write_video(tmp_path / "short.avi", frames, 30, 90)
    with pytest.raises(ValueError, match="has 5 frames, the config says 150"):
        video.read_video(tmp_path / "short.avi", 150)


def test_read_video_keeps_the_asked_frames(tmp_path):
    from lipphys.core.video import write_video

    frames = [np.full((32, 32, 3), 40 * i, np.uint8) for i in range(5)]
    write_video(tmp_path / "v.avi", frames, 30, 95)
    kept = video.read_video(tmp_path / "v.avi", color=True, keep=[3, 0])
    assert kept.shape == (2, 32, 32, 3)
    assert abs(float(kept[0].mean()) - 120) < 3 and float(kept[1].mean()) < 3
    with pytest.raises(ValueError, match=r"has no frames \[9\]"):
        video.read_video(tmp_path / "v.avi", keep=[9])


def test_video_roundtrip_opens_in_opencv(tmp_path, rng):
    frames = [rng.integers(0, 255, (64, 96, 3), dtype=np.uint8) for _ in range(5)]
    path = tmp_path / "v.avi"
    assert video.write_video(path, frames, 30, 95) == 5
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened() and int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 5
    ok, first = cap.read()
    assert ok and first.shape == (64, 96, 3)


def test_split_views_fills_the_other_half_and_flips_the_mirror(rng):
    from lipphys.core.video import split_views

    frame = rng.integers(0, 255, (6, 10)).astype(np.float32)
    direct, mirror = split_views(frame, 4)
    np.testing.assert_array_equal(direct[:, 4:], frame[:, 4:])
    assert np.all(direct[:, :4] == frame[:, 4:].mean())
    # Flipped: the mirror half's pixel u lands at W - 1 - u.
    np.testing.assert_array_equal(mirror[:, 6:], frame[:, :4][:, ::-1])
    assert np.all(mirror[:, :6] == frame[:, :4].mean())
    assert mirror.flags.c_contiguous
    d8, m8 = split_views(frame.astype(np.uint8), 4, fill=128)
    assert d8.dtype == np.uint8 and (d8[:, :4] == 128).all() and (m8[:, :6] == 128).all()


def test_grey_frames_are_the_jpeg_luma_and_other_videos_are_converted(tmp_path, rng):
    """Grey frames of our Motion-JPEG footage come from each frame's compressed bytes (the
    JPEG's own luma); a video of another codec is decoded and converted. Both are the grey
    of the colour frames to within the codec's rounding."""
    from lipphys.core.video import _read_decoded, decode_luma, jpeg_packets, write_video

    frames = [np.clip(rng.normal(120, 40, (48, 64, 3)), 0, 255).astype(np.uint8)
              for _ in range(4)]
    mjpg = tmp_path / "v.avi"
    write_video(mjpg, frames, 30, 95)
    packets = jpeg_packets(mjpg)
    assert len(packets) == 4
    grey = video.read_video(mjpg)
    np.testing.assert_array_equal(grey, np.stack([cv2.imdecode(p, cv2.IMREAD_GRAYSCALE)
                                                  for p in packets]))
    np.testing.assert_array_equal(decode_luma(packets, [3, 1]), grey[[3, 1]])
    np.testing.assert_array_equal(video.read_video(mjpg, keep=[2, 0]), grey[[2, 0]])
    converted, _ = _read_decoded(mjpg, None, color=False)
    assert np.abs(grey.astype(int) - np.stack([converted[k] for k in range(4)])).mean() < 2.0
    # Not JPEG frames: an uncompressed AVI goes the decoding way.
    raw = tmp_path / "raw.avi"
    writer = cv2.VideoWriter(str(raw), 0, 30, (64, 48))
    if not writer.isOpened():
        pytest.skip("this OpenCV cannot write uncompressed AVI")
    for f in frames:
        writer.write(f)
    writer.release()
    assert jpeg_packets(raw) is None
    plain = video.read_video(raw)
    decoded, _ = _read_decoded(raw, None, color=False)
    np.testing.assert_array_equal(plain, np.stack([decoded[k] for k in range(4)]))
    expected = np.stack([cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames])
    assert np.abs(plain.astype(int) - expected).mean() < 4.0


def test_the_footage_holds_each_frames_jpeg_bytes_at_the_configured_quality(tmp_path, rng):
    """The quality reaches the encoder (OpenCV's FFmpeg writer ignored its quality
    property: every quality gave the same bytes), each frame of the file is its JPEG image
    as encoded, and the bytes do not depend on the encoder's threads."""
    base = rng.normal(120, 30, (48, 64, 3))
    frames = [np.clip(base + rng.normal(0, 3, base.shape), 0, 255).astype(np.uint8)
              for _ in range(4)]
    packets = {q: video.encode_frames(frames, q) for q in (40, 75, 95)}
    assert [len(p) for p in packets.values()] == [4, 4, 4]
    sizes = {q: sum(p.size for p in ps) for q, ps in packets.items()}
    assert sizes[40] < sizes[75] < sizes[95]
    grey = np.stack([cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in frames]).astype(float)
    error = {q: np.abs(video.read_video(_written(tmp_path, frames, q)) - grey).mean()
             for q in (40, 95)}
    assert error[95] < error[40]
    threaded = video.encode_frames(frames, 75, threads=3)
    assert all(np.array_equal(a, b) for a, b in zip(packets[75], threaded, strict=True))
    written = video.jpeg_packets(_written(tmp_path, frames, 75))
    assert len(written) == 4
    for data, encoded in zip(written, packets[75], strict=True):
        np.testing.assert_array_equal(data, encoded)


def _written(tmp_path, frames, quality):
    path = tmp_path / f"q{quality}.avi"
    assert video.write_video(path, frames, 30, quality) == len(frames)
    return path


def test_frames_of_different_sizes_are_refused_before_encoding():
    frames = [np.zeros((32, 32, 3), np.uint8), np.zeros((32, 48, 3), np.uint8)]
    with pytest.raises(ValueError, match="one size"):
        video.encode_frames(frames, 75)
    with pytest.raises(ValueError, match="uint8"):
        video.encode_frames([np.zeros((32, 32, 3), np.float32)], 75)


def test_a_frame_of_another_size_is_named_when_decoding():
    small, large = (cv2.imencode(".jpg", np.zeros(shape, np.uint8))[1].reshape(-1)
                    for shape in ((16, 16), (16, 24)))
    with pytest.raises(ValueError, match="clip.avi: frame 1 is 24x16, frame 0 16x16"):
        video.decode_luma([small, large], [0, 1], "clip.avi")
    with pytest.raises(ValueError, match="frame 0 is not a readable JPEG"):
        video.decode_luma([np.zeros(10, np.uint8)], [0], "clip.avi")
