"""The stereo command line on real photographs: OpenCV's own stereo sample (13 pairs of
640x480 photos of a 9x6 board), and the bad inputs a user really gives it."""

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from helpers import REPO

from lipphys.observe import stereo

#: ``../shared/data`` beside the repository (DESIGN.md section 8), or $LIPPHYS_SHARED_DATA.
DATA = Path(os.environ.get("LIPPHYS_SHARED_DATA", REPO.parent / "shared" / "data")) \
    / "opencv-stereo"
pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason=f"{DATA} (OpenCV's stereo sample "
                                "photographs) is not on this machine")
LEFT = sorted(str(p) for p in DATA.glob("left*.jpg"))
RIGHT = sorted(str(p) for p in DATA.glob("right*.jpg"))


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "lipphys.observe.calib", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    yml = tmp_path_factory.mktemp("stereo") / "stereo.yml"
    res = cli("--left", *LEFT, "--right", *RIGHT, "--pattern", 9, 6, "--square", 25,
              "--yaml", yml)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout), yml


def test_every_pair_is_used_and_fits_to_a_third_of_a_pixel(result):
    out, _ = result
    assert len(LEFT) == len(RIGHT) == 13
    assert out["n_pairs"] == 13 and len(out["pairs_used"]) == 13 and not out["pairs_rejected"]
    # SB at full size misses the close-ups (left04, left05); on the image halved it finds them.
    detectors = [d for p in out["pairs_used"] for d in p["detector"]]
    assert set(detectors) <= {"sb x0.5", "sb", "classic", "classic x2"}
    close_ups = [p["detector"][0] for p in out["pairs_used"]
                 if Path(p["left"]).name in ("left04.jpg", "left05.jpg")]
    assert close_ups == ["sb x0.5", "sb x0.5"]
    assert out["rms"] < 0.3 and out["left"]["rms"] < 0.3 and out["right"]["rms"] < 0.3
    assert out["image_size"] == [640, 480]
    for key in ("R", "T", "E", "F"):
        assert np.isfinite(np.asarray(out[key], float)).all()
    assert set(out["rectification"]) == {"R1", "R2", "P1", "P2", "Q"}


def test_agrees_with_a_plain_opencv_calibration_of_the_same_corners(result):
    out, _ = result
    pl, pr, size, used, _ = stereo.detect_pairs(LEFT, RIGHT, (9, 6))
    obj = [stereo.board_points((9, 6), 25)] * len(pl)
    # OpenCV's sample: both cameras and the pair refined together from an initial guess.
    K1 = cv2.initCameraMatrix2D(obj, pl, size)
    K2 = cv2.initCameraMatrix2D(obj, pr, size)
    rms, K1, _, K2, _, _, T, _, _ = cv2.stereoCalibrate(
        obj, pl, pr, K1, np.zeros(5), K2, np.zeros(5), size,
        flags=cv2.CALIB_USE_INTRINSIC_GUESS)
    ours = np.asarray(out["left"]["K"])[0, 0]
    assert abs(ours - K1[0, 0]) / K1[0, 0] < 0.003
    assert abs(out["baseline"] - np.linalg.norm(T)) / np.linalg.norm(T) < 0.005


def test_the_yaml_file_opens_in_opencv(result):
    out, yml = result
    fs = cv2.FileStorage(str(yml), cv2.FILE_STORAGE_READ)
    np.testing.assert_allclose(fs.getNode("M1").mat(), out["left"]["K"])
    np.testing.assert_allclose(fs.getNode("T").mat().ravel(), out["T"])
    assert fs.getNode("Q").mat().shape == (4, 4)
    fs.release()


@pytest.fixture(scope="module")
def big_image(tmp_path_factory):
    path = tmp_path_factory.mktemp("big") / "left02_big.jpg"
    cv2.imwrite(str(path), cv2.resize(cv2.imread(LEFT[1]), (1280, 960)))
    return path


@pytest.mark.parametrize("case, message", [
    ("pattern 6 4", "check --pattern"),
    ("big image", "image size 1280x960 differs"),
    ("square 0", "--square: must be positive"),
    ("pattern 2 2", "at least 3 inner corners"),
    ("uneven", "--left has 13 images but --right has 12"),
    ("no board", "found in both images of only"),
    ("missing", "cannot read this image"),
])
def test_bad_input_gives_one_clear_line_and_a_non_zero_exit(case, message, big_image, tmp_path):
    args = {"pattern 6 4": ["--left", *LEFT, "--right", *RIGHT, "--pattern", 6, 4,
                            "--square", 25],
            "big image": ["--left", LEFT[0], big_image, *LEFT[2:], "--right", *RIGHT,
                          "--pattern", 9, 6, "--square", 25],
            "square 0": ["--left", *LEFT, "--right", *RIGHT, "--pattern", 9, 6, "--square", 0],
            "pattern 2 2": ["--left", *LEFT, "--right", *RIGHT, "--pattern", 2, 2,
                            "--square", 25],
            "uneven": ["--left", *LEFT, "--right", *RIGHT[:-1], "--pattern", 9, 6,
                       "--square", 25],
            "no board": ["--left", *[DATA / "fruits.jpg"] * 3, "--right",
                         *[DATA / "fruits.jpg"] * 3, "--pattern", 9, 6, "--square", 25],
            "missing": ["--left", tmp_path / "nothing.jpg", "--right", RIGHT[0],
                        "--pattern", 9, 6, "--square", 25]}[case]
    res = cli(*args, cwd=tmp_path)
    assert res.returncode != 0
    assert message in res.stderr, res.stderr
    assert "Traceback" not in res.stderr and res.stdout == ""
    last = [ln for ln in res.stderr.splitlines() if "error" in ln]
    assert len(last) == 1, res.stderr


def test_verbose_says_which_detector_found_each_pair(tmp_path):
    res = cli("--left", *LEFT[:4], "--right", *RIGHT[:4], "--pattern", 9, 6, "--square", 25,
              "--verbose", cwd=tmp_path)
    assert res.returncode == 0
    assert sum("found" in ln for ln in res.stderr.splitlines()) == 4
    assert Path(LEFT[0]).name in res.stderr
