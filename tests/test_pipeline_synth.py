"""The synthetic footage as the DAG wrote it (runs the pipeline once per session)."""

import cv2
import numpy as np

from lipphys.io import load_json, load_npz
from lipphys.scene import Camera, Mirror


def ink_visible(gray, uv, inner=1.5, ring=(6.0, 9.0)):
    """Whether an ink dot shows at each uv: the darkest spot within ``inner`` px is ink-dark
    and at least 25 grey levels darker than the bright part (75th percentile) of a
    surrounding ring, (K,) bool."""
    H, W = gray.shape
    out = np.zeros(len(uv), dtype=bool)
    yy, xx = np.mgrid[-10:11, -10:11]
    for k, (u, v) in enumerate(uv):
        iu, iv = int(round(u)), int(round(v))
        if not (10 <= iu < W - 10 and 10 <= iv < H - 10):
            continue
        win = gray[iv - 10:iv + 11, iu - 10:iu + 11]
        r = np.hypot(xx + iu - u, yy + iv - v)
        centre = win[r <= inner].min()
        bright = np.percentile(win[(r >= ring[0]) & (r <= ring[1])], 75)
        out[k] = centre < 70 and bright - centre > 25
    return out


def test_truth_file_keys(pipeline):
    truth = load_npz(pipeline / "results/synth/truth.npz",
                     required=("nodes", "markers", "nose", "head_R", "head_t", "articulation",
                               "occluded"))
    assert truth["nodes"].shape == (150, 204, 3)
    assert truth["occluded"].shape == (150, 17, 2)


def test_footage_every_mark_visible_unless_occluded(pipeline):
    truth = load_npz(pipeline / "results/synth/truth.npz")
    sc = load_json(pipeline / "results/synth/scene.json")
    cam = Camera.from_dict(sc["camera"])
    m = sc["mirror"]
    mirror = Mirror(np.array(m["normal"]), m["d"], np.array(m["centre"]),
                    np.array(m["half_size"]))
    cap = cv2.VideoCapture(str(pipeline / "results/synth/footage.avi"))
    assert cap.isOpened()
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 150
    missing = []
    for f in range(150):
        ok, bgr = cap.read()
        assert ok, f"frame {f} unreadable"
        gray = cv2.GaussianBlur(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY).astype(float), (0, 0), 0.8)
        pts = np.concatenate([truth["markers"][f], truth["nose"][f][None]])
        for view, uv in enumerate((cam.project(pts)[0], cam.project(mirror.reflect(pts))[0])):
            visible = ink_visible(gray, uv)
            hidden = truth["occluded"][f, :, view]
            missing += [(f, view, k) for k in np.flatnonzero(~visible & ~hidden)]
    assert not missing, f"marks not visible though not occluded: {missing[:10]}"


def test_contact_sheet_and_calibration_images(pipeline):
    sheet = cv2.imread(str(pipeline / "results/synth/contact_sheet.png"))
    assert sheet is not None and sheet.std() > 10
    calib = sorted((pipeline / "results/synth/calibration").glob("*.png"))
    assert len(calib) >= 15
