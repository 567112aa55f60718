import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from lipphys.core.geometry import Camera
from lipphys.observe import calib


def test_calibration_recovers_known_rig(rng):
    """Synthetic target projected through a known camera and mirror (no rendering)."""
    from lipphys.core.geometry import Mirror, flipped_virtual_camera

    K = np.array([[1800.0, 0, 630], [0, 1800.0, 365], [0, 0, 1]])
    cam = Camera(K, np.eye(3), np.zeros(3), (1280, 720))
    n = np.array([0.9, 0.0, 0.43])
    n /= np.linalg.norm(n)
    mirror = Mirror(n, float(n @ np.array([-120.0, 0, 420])), np.zeros(3), np.ones(2))
    obj = calib.board_points((9, 6), 6.0)
    direct, seen = [], []
    from lipphys.synth.speaker import euler_to_matrix
    for _ in range(15):
        R = euler_to_matrix(rng.uniform(-0.4, 0.4, 3))[0] @ np.diag([1, -1, -1.0])
        t = np.array([0, 0, 450.0]) + rng.uniform(-15, 15, 3)
        X = obj @ R.T + t
        direct.append(cam.project(X)[0].astype(np.float32))
        seen.append(cam.project(mirror.reflect(X))[0].astype(np.float32))
    res = calib.calibrate_rig(direct, seen, obj, (1280, 720))
    np.testing.assert_allclose(res["K"], K, rtol=1e-4, atol=0.05)
    # The same plane, written with the normal toward the camera's side.
    sign = np.sign(res["mirror_d"]) * np.sign(mirror.d)
    np.testing.assert_allclose(sign * res["mirror_normal"], mirror.normal, atol=1e-5)
    assert sign * res["mirror_d"] == pytest.approx(mirror.d, abs=1e-3)
    virt = flipped_virtual_camera(cam, mirror)
    np.testing.assert_allclose(res["mirror_flipped"]["R"], virt.R.tolist(), atol=1e-6)
    assert res["rms_direct"] < 1e-3 and res["rms_mirror"] < 1e-3


def ideal_checkerboard(K, R, t, pattern, square, size, samples=4, blur=0.7, noise=2.0,
                       seed=0):
    """A checkerboard imaged by an area-integrating pinhole camera (no renderer involved).

    Each pixel averages ``samples``^2 points of the exact board-to-image homography, then blur,
    noise and 8-bit quantization. Returns the image and the true corner pixels, (K, 2).
    """
    nx, ny = pattern
    H = K @ np.column_stack([R[:, 0], R[:, 1], t])
    W, Hh = size
    o = (np.arange(samples) + 0.5) / samples - 0.5
    u = (np.arange(W)[:, None] + o).ravel()
    v = (np.arange(Hh)[:, None] + o).ravel()
    U, V = np.meshgrid(u, v)
    p = np.stack([U, V, np.ones_like(U)], -1) @ np.linalg.inv(H).T
    i = np.floor(p[..., 0] / p[..., 2] / square).astype(int)
    j = np.floor(p[..., 1] / p[..., 2] / square).astype(int)
    inside = (i >= -2) & (i <= nx) & (j >= -2) & (j <= ny)
    black = inside & (i >= -1) & (i < nx) & (j >= -1) & (j < ny) & ((i + j) % 2 == 0)
    img = np.where(inside, np.where(black, 20.0, 235.0), 100.0)
    img = img.reshape(Hh, samples, W, samples).mean(axis=(1, 3)).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), blur) + noise * np.random.default_rng(seed) \
        .standard_normal(img.shape).astype(np.float32)
    obj = calib.board_points(pattern, square).astype(float)
    q = np.column_stack([obj[:, :2], np.ones(len(obj))]) @ H.T
    return np.clip(np.rint(img), 0, 255).astype(np.uint8), q[:, :2] / q[:, 2:]


@pytest.mark.parametrize("yaw_deg", [0.0, 50.0])
@pytest.mark.parametrize("window_px", [5, 30])
def test_refined_corners_are_unbiased_on_foreshortened_squares(yaw_deg, window_px):
    """No offset and no scale about the board's centre (what biases the focal length), also on
    a board turned 50 deg away (squares ~17 px wide, as in the mirror view; there SB alone is
    off by 0.05 px on average and expands the board by 9e-4) and with a window far too large
    for the squares (clamped)."""
    from lipphys.synth.speaker import euler_to_matrix

    K = np.array([[2000.0, 0, 319.5], [0, 2000.0, 239.5], [0, 0, 1]])
    R = euler_to_matrix(np.radians([8.0, yaw_deg, 5.0]))[0]
    obj_centre = np.array([24.0, 15.0, 0.0])
    t = np.array([0.0, 0.0, 450.0]) - R @ obj_centre
    img, true = ideal_checkerboard(K, R, t, (9, 6), 6.0, (640, 480))
    found = calib.find_corners(img, (9, 6), window_px)
    assert found is not None
    err = found[np.argmin(np.linalg.norm(found[:, None] - true[None], axis=2), axis=0)] - true
    assert np.sqrt((err ** 2).sum(1).mean()) < 0.1
    assert np.abs(err.mean(axis=0)).max() < 0.015
    r = true - true.mean(axis=0)
    assert abs((err * r).sum() / (r * r).sum()) < 3e-4


def test_every_detector_of_the_chain_refines_to_the_same_corners(monkeypatch):
    """SB on the halved image, SB on the full one and the classic detector (what finds
    boards SB misses) are three derivations of one grid: refined on the full image they
    agree to the refinement's own tolerance (1e-4 px steps), and each is used in turn when
    the ones before it find nothing."""
    from lipphys.observe import corners
    from lipphys.synth.speaker import euler_to_matrix

    K = np.array([[2000.0, 0, 319.5], [0, 2000.0, 239.5], [0, 0, 1]])
    R = euler_to_matrix(np.radians([8.0, 30.0, 5.0]))[0]
    t = np.array([0.0, 0.0, 450.0]) - R @ np.array([24.0, 15.0, 0.0])
    img, true = ideal_checkerboard(K, R, t, (9, 6), 6.0, (640, 480))
    sb = cv2.findChessboardCornersSB
    found = {}
    for method, fails_below in (("sb x0.5", 0.0), ("sb", 0.9), ("classic", 2.0)):
        # SB "fails" on images smaller than ``fails_below`` of the original width.
        def patched(image, pattern, flags, fails_below=fails_below):
            if image.shape[1] < fails_below * img.shape[1] or fails_below > 1:
                return False, None
            return sb(image, pattern, flags)

        monkeypatch.setattr(cv2, "findChessboardCornersSB", patched)
        pts, used = corners.find_corners(img, (9, 6), 5, return_method=True)
        assert used == method
        found[method] = corners.physical_order(pts, img, (9, 6))
    monkeypatch.setattr(cv2, "findChessboardCornersSB", sb)
    for method in ("sb", "classic"):
        np.testing.assert_allclose(found[method], found["sb x0.5"], atol=2e-3)
    err = np.linalg.norm(found["sb x0.5"][:, None] - true[None], axis=2).min(axis=1)
    assert err.max() < 0.3


def test_calibration_needs_three_images(tmp_path):
    img = np.full((100, 200), 128, np.uint8)
    paths = []
    for i in range(4):
        p = tmp_path / f"blank_{i}.png"
        cv2.imwrite(str(p), img)
        paths.append(p)
    with pytest.raises(ValueError, match=r"found in both views in only 0 of 4 images"):
        calib.calibrate_images(paths, (9, 6), 6.0, 100)


def _known_rig_views(rng, n_images=4):
    from lipphys.synth.speaker import euler_to_matrix

    K = np.array([[1800.0, 0, 630], [0, 1800.0, 365], [0, 0, 1]])
    n = np.array([0.9, 0.0, 0.43])
    n /= np.linalg.norm(n)
    d = float(n @ np.array([-120.0, 0, 420]))
    obj = calib.board_points((9, 6), 6.0).astype(float)
    poses, direct, seen = [], [], []
    A = np.eye(3) - 2 * np.outer(n, n)
    cam = Camera(K, np.eye(3), np.zeros(3), (1280, 720))
    for _ in range(n_images):
        R = euler_to_matrix(rng.uniform(-0.4, 0.4, 3))[0] @ np.diag([1, -1, -1.0])
        t = np.array([0, 0, 450.0]) + rng.uniform(-15, 15, 3)
        X = obj @ R.T + t
        direct.append(cam.project(X)[0].astype(np.float32))
        seen.append(cam.project(X @ A.T + 2 * d * n)[0].astype(np.float32))
        poses.append(np.concatenate([cv2.Rodrigues(R)[0].ravel(), t]))
    return K, n, d, obj, np.array(poses), direct, seen


def test_rig_parameters_pack_and_unpack_exactly(rng):
    K, n, d, _, poses, _, _ = _known_rig_views(rng)
    x = calib.pack_rig(K, [0.1, -0.2], 3.0 * n, d, poses)
    K2, dist, n2, d2, poses2 = calib.unpack_rig(x, 2)
    np.testing.assert_array_equal(K2, K)
    np.testing.assert_array_equal(dist, [0.1, -0.2, 0, 0, 0])
    np.testing.assert_allclose(n2, n, atol=1e-15)  # the normal comes back unit length
    assert d2 == d and np.array_equal(poses2, poses.ravel())


def test_rig_residuals_vanish_at_the_true_rig_and_see_a_tilted_mirror(rng):
    K, n, d, obj, poses, direct, seen = _known_rig_views(rng)
    args = (obj, obj @ calib.MIRROR_X, direct, seen, 0)
    r = calib.rig_residuals(calib.pack_rig(K, [], n, d, poses), *args)
    assert r.shape == (len(direct) * 2 * len(obj) * 2,)
    assert np.abs(r).max() < 1e-3  # float32 corners
    tilted = n + np.array([0.0, 0.01, 0.0])
    r = calib.rig_residuals(calib.pack_rig(K, [], tilted, d, poses), *args).reshape(
        len(direct), 2, -1)
    assert np.abs(r[:, 0]).max() < 1e-3 and np.abs(r[:, 1]).max() > 1.0  # only the mirror


def test_the_rig_jacobian_equals_central_differences_of_the_residuals(rng):
    """The analytic Jacobian (through OpenCV's own derivatives and the mirror's chain rule)
    against central differences, at a rig with radial distortion and an unnormalized normal
    (its free length is one of the parameters)."""
    K, n, d, obj, poses, direct, seen = _known_rig_views(rng)
    args = (obj, obj @ calib.MIRROR_X, direct, seen, 2)
    x = calib.pack_rig(K, [0.08, -0.2], 1.7 * n, d, poses)
    analytic = calib.rig_jacobian(x, *args)
    step = 1e-6 * np.maximum(np.abs(x), 1.0)
    numeric = np.column_stack([
        (calib.rig_residuals(x + h * e, *args) - calib.rig_residuals(x - h * e, *args)) / (2 * h)
        for h, e in zip(step, np.eye(len(x)), strict=True)])
    assert analytic.shape == numeric.shape
    np.testing.assert_allclose(analytic, numeric, atol=1e-6 * np.abs(numeric).max())
    # Each image's rows depend on its own pose only.
    k4 = 4 * len(obj)
    assert not analytic[:k4, 10 + 6:].any()


@pytest.mark.parametrize("command", [[sys.executable, "-m", "lipphys.observe.calib"],
                                     [str(Path(sys.executable).with_name("lipphys-calib"))]])
def test_command_line_runs_as_a_module_and_as_a_console_script(command, tmp_path):
    res = subprocess.run([*command, "--help"], capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "--rig" in res.stdout and "--left" in res.stdout
    res = subprocess.run([*command, "--left", "nothing.png", "--right", "nothing.png",
                          "--pattern", "9", "6", "--square", "25"], capture_output=True,
                         text=True, cwd=tmp_path)
    assert res.returncode == 2 and "cannot read" in res.stderr


def test_the_rig_s_own_uncertainty_is_the_spread_of_its_estimates_over_noise():
    """The standard errors ``calibrate_rig`` reports from its residuals alone (its Jacobian
    and their spread) are the spread of its estimates over independent draws of the corner
    noise: the same corners, the same rig, 40 noises of 0.05 px."""
    rng = np.random.default_rng(11)
    K, n, d, obj, _, direct, seen = _known_rig_views(rng, n_images=12)
    estimates, reported = [], []
    for _ in range(40):
        noisy = [[(p + rng.normal(0.0, 0.05, p.shape)).astype(np.float32) for p in view]
                 for view in (direct, seen)]
        res = calib.calibrate_rig(*noisy, obj, (1280, 720))
        estimates.append([0.5 * (res["K"][0, 0] + res["K"][1, 1]), res["K"][0, 2],
                          res["K"][1, 2], res["baseline_mm"]])
        u = res["uncertainty"]
        reported.append([u["focal_se_px"], *np.sqrt(np.diag(u["principal_point_covariance_px2"])),
                         u["baseline_se_mm"]])
    spread = np.std(estimates, axis=0, ddof=1)
    se = np.mean(reported, axis=0)
    # 40 draws pin a standard deviation to about 11 % (one sigma): within a third.
    np.testing.assert_allclose(spread, se, rtol=0.33)
    # ... and the truth lies within the spread (no bias at this noise).
    truth = [K[0, 0], K[0, 2], K[1, 2], 2 * abs(d)]
    assert np.all(np.abs(np.mean(estimates, axis=0) - truth) < 3 * spread / np.sqrt(40) + 1e-6)
