import numpy as np

from lipphys.observe import normalize


def test_normalization_recovers_and_is_invariant_to_rigid_motion(lip, rng):
    from lipphys.model.mesh import LOWER_OUTER, UPPER_OUTER
    from lipphys.synth.speaker import euler_to_matrix

    marks = lip.nodes[lip.markers] * 16.0
    nose = np.array([0.0, 30.0, 20.0])
    T = 5
    base = np.concatenate([marks, nose[None]])[None].repeat(T, 0)
    base[1:, :16] += rng.normal(scale=0.5, size=(T - 1, 16, 3))  # lips deform
    R = euler_to_matrix(rng.uniform(-0.3, 0.3, (T, 3)))
    t = rng.normal(scale=30, size=(T, 3))
    moved = np.einsum("tij,tnj->tni", R, base) + t[:, None]
    up_world = np.array([0.0, 1.0, 0.0])
    a = normalize.normalize(base, lip.nodes[lip.markers], UPPER_OUTER, LOWER_OUTER,
                            up=up_world)
    # Give the moved data the same "up" in its own frame: the head pose is what is removed.
    b = [normalize.normalize(moved[f:f + 1], lip.nodes[lip.markers], UPPER_OUTER, LOWER_OUTER,
                             up=R[f] @ up_world)["head_R"][0] for f in range(T)]
    for f in range(T):
        np.testing.assert_allclose(b[f] @ R[f], a["head_R"][f], atol=1e-9)
    # The reference frame is the model itself scaled by 16: recovered exactly.
    np.testing.assert_allclose(a["fit_scale"], 16.0, rtol=1e-6)
    np.testing.assert_allclose(a["markers"][0], lip.nodes[lip.markers], atol=1e-6)


def test_similarity_fit_recovers_known_transform(rng):
    from lipphys.synth.speaker import euler_to_matrix

    m = rng.normal(size=(16, 3))
    R = euler_to_matrix(np.array([[0.2, -0.1, 0.3]]))[0]
    s = np.array([17.0, 15.0, 12.0])
    t = np.array([1.0, 2.0, -3.0])
    d = (m * s) @ R.T + t
    R_, s_, t_, rms = normalize.fit_similarity_per_axis(m, d)
    np.testing.assert_allclose(R_, R, atol=1e-8)
    np.testing.assert_allclose(s_, s, rtol=1e-8)
    assert rms < 1e-8


def test_low_rank_completion_recovers_a_low_rank_matrix_and_keeps_what_was_measured(rng):
    T, D, k = 150, 24, 4
    X = rng.normal(size=(T, k)) @ rng.normal(size=(k, D)) + rng.normal(size=D)
    holes = rng.random((T, D)) < 0.3
    holes[:, 5] = True  # a coordinate never measured
    Y = np.where(holes, np.nan, X)
    out = normalize.complete_low_rank(Y, k)
    np.testing.assert_array_equal(out[~holes], X[~holes])
    assert np.isnan(out[:, 5]).all()
    filled = holes.copy()
    filled[:, 5] = False
    np.testing.assert_allclose(out[filled], X[filled], atol=1e-6)
    # Too low a rank cannot: the fit is the best rank-2 one, not the data.
    assert np.abs(normalize.complete_low_rank(Y, 2)[filled] - X[filled]).max() > 0.1
    np.testing.assert_array_equal(normalize.complete_low_rank(Y, 0), Y)


def test_lip_planes_from_the_completed_marks_do_not_turn_with_the_marks_missing(lip, rng):
    """A clip whose head turns a little while the lips open and spread: with an outer mark
    of each lip lost in a third of the frames, the planes fitted to each frame's own marks
    turn the head frame of those frames; fitted to the completed marks (the rank chosen on
    held-out runs: about the head's three rotations and the lips' two gestures), they keep
    it, within a small part of that. The markers keep the measured marks only."""
    from lipphys.model.mesh import LOWER_OUTER, UPPER_OUTER
    from lipphys.synth.speaker import euler_to_matrix

    T = 120
    marks = lip.nodes[lip.markers] * 16.0
    gestures = rng.normal(scale=1.5, size=(2, 16, 3))  # opening and spreading, mm
    weights = np.column_stack([np.sin(np.linspace(0, 6, T)), np.cos(np.linspace(0, 4, T))])
    lips = marks + np.einsum("tg,gnc->tnc", weights, gestures)
    R = euler_to_matrix(0.05 * np.column_stack([np.sin(np.linspace(0, 3, T)),
                                                np.cos(np.linspace(0, 2, T)),
                                                np.sin(np.linspace(0, 5, T))]))
    nose = np.array([0.0, 30.0, 20.0])
    xyz = np.einsum("tij,tnj->tni", R, np.concatenate(
        [lips, np.broadcast_to(nose, (T, 1, 3))], axis=1)) + 50.0
    gone = xyz.copy()
    lost = rng.random(T) < 0.35
    lost[0] = False  # the reference frame
    gone[lost, UPPER_OUTER[1]] = gone[lost, LOWER_OUTER[-2]] = np.nan
    args = (marks / 16.0, UPPER_OUTER, LOWER_OUTER)
    up = np.array([0.0, 1.0, 0.0])
    whole = normalize.normalize(xyz, *args, up=up)["head_R"]

    def turned(head_R):
        rel = np.einsum("tij,tkj->tik", head_R, whole)[lost]
        return np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)))

    subset = turned(normalize.normalize(gone, *args, up=up)["head_R"])
    out = normalize.normalize(gone, *args, up=up, completion_max_rank=8)
    completed = turned(out["head_R"])
    assert subset.max() > 0.5  # degrees: the subsets' planes turn the head frame
    assert completed.max() < 0.2 * subset.max()
    assert 3 <= out["completion_rank"] <= 6
    np.testing.assert_array_equal(np.isnan(out["markers"]).any(-1)[:, UPPER_OUTER[1]], lost)
    # Nothing missing: the same head frame either way.
    same = normalize.normalize(xyz, *args, up=up, completion_max_rank=8)
    np.testing.assert_allclose(same["head_R"], whole, atol=1e-12)
    assert same["completion_rank"] == 0


def test_the_completion_rank_is_the_one_that_predicts_held_out_runs_of_a_point(rng):
    """On points moving in a rank-4 way (plus a little noise) with runs of them missing, the
    rank chosen is 4: fewer cannot follow them, more fill the holes with the noise."""
    T, M, k = 150, 12, 4
    coef = np.cumsum(rng.normal(size=(T, k)), axis=0)
    points = (coef @ rng.normal(size=(k, 3 * M))).reshape(T, M, 3)
    points += rng.normal(scale=0.01, size=points.shape)
    gone = points.copy()
    for m in range(M):
        a = rng.integers(0, T - 30)
        gone[a:a + 30, m] = np.nan
    assert normalize.completion_rank(gone, 8) == k
    assert normalize.completion_rank(points, 8) == 0  # nothing missing: nothing to fill
    assert normalize.completion_rank(gone, 0) == 0
