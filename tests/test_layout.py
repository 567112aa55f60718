import inspect

import numpy as np

from lipphys.observe import layout


def test_carry_along_follows_an_affine_stretch_and_falls_back_to_a_line_then_a_shift(rng):
    before = rng.uniform(0, 50, (6, 2))
    A, b = np.array([[1.1, 0.05], [-0.02, 1.3]]), np.array([4.0, -7.0])
    point = np.array([20.0, 30.0])
    np.testing.assert_allclose(layout.carry_along(before, before @ A + b, point), point @ A + b,
                               atol=1e-9)
    # Neighbours along a line (a lip's marks along its vermilion) cannot fix an affine map's
    # stretch across the line: a point off it is carried by their shift and the line's
    # stretch, its offset across the line kept.
    def unit(angle):
        return np.array([np.cos(angle), np.sin(angle)])

    phi, stretch, centre = 0.4, 1.3, np.array([50.0, 20.0])
    x = np.array([-30.0, -10.0, 5.0, 25.0])
    line = centre + (x - x.mean())[:, None] * unit(phi)
    moved = b + centre + stretch * (x - x.mean())[:, None] * unit(phi)
    alpha, beta = 12.0, -9.0
    off_line = centre + alpha * unit(phi) + beta * unit(phi + np.pi / 2)
    np.testing.assert_allclose(
        layout.carry_along(line, moved, off_line),
        b + centre + stretch * alpha * unit(phi) + beta * unit(phi + np.pi / 2), atol=1e-9)
    # Moved by an affine map, a point on the line goes as far along it as the map takes it;
    # one off it is not merely shifted.
    moved = line @ A + b
    on_line = line[0] + 7 * unit(phi)
    carried = layout.carry_along(line, moved, on_line)
    np.testing.assert_allclose((carried - moved.mean(0)) @ unit(phi),
                               (on_line @ A + b - moved.mean(0)) @ unit(phi), atol=1e-9)
    assert np.linalg.norm(layout.carry_along(line, moved, point)
                          - (point + moved.mean(0) - line.mean(0))) > 1.0
    # Fewer than three neighbours, or affine=False: their mean shift, exactly.
    np.testing.assert_allclose(layout.carry_along(line[:2], moved[:2], point),
                               point + moved[:2].mean(0) - line[:2].mean(0))
    np.testing.assert_allclose(layout.carry_along(before, before @ A + b, point, affine=False),
                               point + (before @ A + b).mean(0) - before.mean(0))


def test_layout_misfit_spots_a_mark_on_another_lip(lip):
    """A mark that moves with its lip fits; one sitting on a mark of the other lip does not."""
    marks = lip.nodes[lip.markers]
    groups = layout.motion_neighbours(marks)
    upper = [p for p in range(16) if marks[p, 1] > 0.05]
    assert all(set(groups[p]) <= set(upper) for p in upper)
    first = np.concatenate([marks[:, :2] * [100, -100] + [640, 360], [[640, 250]]])
    now = first.copy()
    lower = marks[:, 1] < -0.05
    now[np.flatnonzero(lower)] += [0, 30]  # the jaw opens: the lower lip moves down
    one_lip = np.flatnonzero(np.abs(marks[:, 1]) > 0.05)
    assert all(layout.layout_misfit(first, now, p, groups[p]) < 1e-6 for p in one_lip)
    # A corner moves with both lips, halfway here; the lips' joint affine map is close.
    corner = int(np.flatnonzero(np.abs(marks[:, 1]) <= 0.05)[0])
    halfway = now.copy()
    halfway[corner] += [0, 15]
    assert layout.layout_misfit(first, halfway, corner, groups[corner]) < 10
    swapped = now.copy()
    swapped[8] = now[10]  # mark 8 (upper) found on mark 10's dot (lower)
    assert layout.layout_misfit(first, swapped, 8, groups[8]) > 25


def test_layout_misfit_follows_a_widening_lip_whose_marks_lie_along_a_line(lip):
    """Marks painted along the vermilion lie nearly in a line in the image (their spread across
    it a small part of their spread along it): the mouth widening by a fifth moves each as
    its lip's marks do, while a mark on the other lip's dot still stands out."""
    marks = lip.nodes[lip.markers]
    groups = layout.motion_neighbours(marks)
    # The layout squeezed towards the mouth line: each lip a thin band.
    first = np.concatenate([marks[:, :2] * [100, -12] + [640, 360], [[640, 250]]])
    upper = np.flatnonzero(marks[:, 1] > 0.05)
    spread = np.linalg.svd(first[upper] - first[upper].mean(0), compute_uv=False)
    # Too thin for carry_along's affine map, by its own rule.
    min_spread = inspect.signature(layout.carry_along).parameters["min_spread"].default
    assert spread[1] < min_spread * spread[0]
    stretch_along = np.diag([1.2, 1.0])  # the lips' line runs along the image rows here
    now = (first - [640, 360]) @ stretch_along + [640, 360] + [3.0, -2.0]
    one_lip = np.flatnonzero(np.abs(marks[:, 1]) > 0.05)
    misfit = [layout.layout_misfit(first, now, p, groups[p]) for p in one_lip]
    # Not exact: each lip's own line is not quite along the rows.
    assert max(misfit) < 1.0
    shifted = [np.linalg.norm(first[p] + (now[groups[p]] - first[groups[p]]).mean(0) - now[p])
               for p in one_lip]
    assert max(shifted) > 10.0  # what a mean shift would have left
    swapped = now.copy()
    swapped[8] = now[10]  # mark 8 (upper) found on mark 10's dot (lower)
    assert layout.layout_misfit(first, swapped, 8, groups[8]) > 25


def test_the_lip_groups_split_the_layout_into_upper_lower_and_corners(lip):
    """Every lip mark is in exactly one group: above the mouth line, below it, or on it (the
    two corners, left and right); the layout is mirror-symmetric, so the lips pair up."""
    from lipphys.core.marks import lip_groups

    marks = lip.nodes[lip.markers]
    upper, lower, corners = lip_groups(marks)
    assert sorted(np.concatenate([upper, lower, corners]).tolist()) == list(range(16))
    assert len(corners) == 2 and np.sign(marks[corners, 0]).sum() == 0
    assert len(upper) == len(lower) == 7
    assert (marks[upper, 1] > 0).all() and (marks[lower, 1] < 0).all()
    # the neighbours of a corner are both lips
    groups = layout.motion_neighbours(marks)
    assert set(groups[corners[0]]) == set(upper) | set(lower)


def _disc(img, centre, radius, value):
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    img[np.hypot(xx - centre[0], yy - centre[1]) < radius] = value


def test_a_corner_dot_merged_with_the_mouth_line_is_still_labelled(lip):
    """The mouth line runs into a corner dot: dark blobs (connected regions) see one long
    streak and drop the dot, but it is a prominent top-hat peak; and a few freckles make
    enough blobs that the blob candidates alone would be labelled without it."""
    marks = lip.nodes[lip.markers]
    true = np.concatenate([marks[:, :2] * [110, -110] + [320, 380], [[320, 230]]])
    img = np.full((720, 640), 200.0, np.float32)
    for p in true:
        _disc(img, p, 3.2, 40.0)
    left = int(np.argmin(true[:16, 0]))
    y = int(round(true[left, 1]))
    x0 = int(round(true[left, 0]))
    img[y - 1:y + 2, x0:x0 + 90] = 70.0  # the mouth line, running into the left corner's dot
    for f in ([150, 500], [470, 520], [200, 600], [460, 250]):  # freckles
        _disc(img, f, 2.6, 90.0)
    start, _ = layout.label_first_frame(img, marks, 25.0, edge=700)
    err = np.linalg.norm(start - true, axis=1)
    assert err.max() < 1.5, np.round(err, 1)


def test_knots_on_the_mouth_line_are_no_dots_in_the_first_frame(lip):
    """A subject's marks off the model's layout: two of them painted 6 px above their places
    in it, where the closed mouth's line carries two knots of shading. The layout fit alone
    takes the knots (they sit exactly where the layout says); with the line test they are
    no candidates and the dots are labelled."""
    marks = lip.nodes[lip.markers]
    layout_at = np.concatenate([marks[:, :2] * [110, -110] + [320, 380], [[320, 230]]])
    true = layout_at.copy()
    moved = [8, 9]
    true[moved, 1] -= 6.0
    img = np.full((720, 640), 200.0, np.float32)
    for p in true:
        _disc(img, p, 3.2, 40.0)
    for p in layout_at[moved]:
        y, x = int(round(p[1])), int(round(p[0]))
        img[y - 1:y + 2, x - 25:x + 26] = 80.0  # a stretch of the mouth line
        _disc(img, p, 2.4, 60.0)  # and a knot on it
    blind, _ = layout.label_first_frame(img, marks, 25.0, edge=700)
    assert np.linalg.norm(blind[moved] - layout_at[moved], axis=1).max() < 1.5  # the knots
    start, _ = layout.label_first_frame(img, marks, 25.0, edge=700, max_line_ratio=0.7)
    err = np.linalg.norm(start - true, axis=1)
    assert err.max() < 1.5, np.round(err, 1)


def test_a_faint_knot_at_a_marks_layout_place_does_not_take_the_place_of_its_dot(lip):
    """A subject's dots lie some pixels off the model's layout (here 4 px RMS). Where mark
    p's dot lies 6 px off its place and a faint knot of shading (a twentieth of the dots'
    darkness) sits right at the place, the nearest candidate is the knot; weighed by how
    dark each is, the dot wins, and no other mark changes."""
    marks = lip.nodes[lip.markers]
    place = np.column_stack([marks[:, 0], -marks[:, 1]]) * 100 + [640, 360]
    dots = place + np.random.default_rng(3).normal(scale=4.0, size=place.shape)
    nose = [place[:, 0].mean(), place[:, 1].min() - 60]
    for p in (0, 5, 7, 13):
        for off in ([6.0, 0.0], [0.0, 6.0]):
            here = dots.copy()
            here[p] = place[p] + off
            cand = np.vstack([nose, here, place[p]])
            by_place = layout.label_dots(cand, marks)
            np.testing.assert_allclose(by_place[p], place[p])
            weighed = layout.label_dots(cand, marks,
                                        darkness=np.r_[60.0, np.full(16, 60.0), 3.0])
            np.testing.assert_allclose(weighed[p], here[p])
            np.testing.assert_allclose(np.delete(weighed, p, axis=0),
                                       np.delete(np.vstack([here, [nose]]), p, axis=0))


def test_the_highest_lip_dot_does_not_pass_for_the_nose(lip):
    """The strongest candidate is the highest upper-lip dot, and a spot of shading lies just
    below it, where that mark's dot could be: taking the lip dot for the nose, the layout
    fits the other lip dots and the spot well. The nose is the dot far above the mouth (as
    on a face, ``NOSE_ABOVE_MOUTH_SPREADS``), not a lip dot a few pixels above the rest."""
    marks = lip.nodes[lip.markers]
    place = np.column_stack([marks[:, 0], -marks[:, 1]]) * 100 + [640, 360]
    dots = place + np.random.default_rng(5).normal(scale=1.0, size=place.shape)
    top = int(np.argmin(dots[:, 1]))
    width = np.ptp(dots[:, 0])
    assert dots[top, 1] < np.delete(dots, top, axis=0)[:, 1].min()
    nose = [place[:, 0].mean(), place[:, 1].min() - 0.4 * width]
    spot = dots[top] + [0.0, 2.0]
    cand = np.vstack([dots[top], np.delete(dots, top, axis=0), spot, nose])
    labels = layout.label_dots(cand, marks)
    np.testing.assert_allclose(labels[16], nose)
    np.testing.assert_allclose(labels[top], dots[top])


def test_a_dot_missing_from_the_candidates_costs_one_mark_not_a_chain(lip):
    """With one mark's dot not among the candidates (merged with a lip's rim), the
    one-to-one fit by distance shifts its neighbours, each onto the next dot; weighed, the
    mark goes unassigned and takes its place in the fitted layout, every other mark its dot."""
    marks = lip.nodes[lip.markers]
    place = np.column_stack([marks[:, 0], -marks[:, 1]]) * 100 + [640, 360]
    dots = place + np.random.default_rng(3).normal(scale=2.0, size=place.shape)
    nose = [place[:, 0].mean(), place[:, 1].min() - 60]
    for p in (3, 6, 12, 15):
        others = np.delete(np.arange(16), p)
        cand = np.vstack([nose, dots[others], [[400, 600], [900, 150]]])
        by_place = layout.label_dots(cand, marks)
        assert not np.allclose(by_place[others], dots[others])  # a chain moved
        weighed = layout.label_dots(cand, marks, darkness=np.full(len(cand), 60.0))
        np.testing.assert_allclose(weighed[others], dots[others])
        assert np.linalg.norm(weighed[p] - place[p]) < 5.0


def test_candidates_of_no_layout_are_refused_by_the_fit_not_by_numpy(lip):
    """Three of the sixteen dots among scattered spots of any darkness: the weighed fit may
    find few marks; it says the dots do not match the layout (or find no nose), and never
    fails inside the assignment."""
    import warnings

    marks = lip.nodes[lip.markers]
    place = np.column_stack([marks[:, 0], -marks[:, 1]]) * 100 + [640, 360]
    rng = np.random.default_rng(0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for _ in range(12):
            cand = np.vstack([place[rng.choice(16, 3, replace=False)],
                              rng.uniform([200, 100], [1100, 700],
                                          size=(int(rng.integers(14, 30)), 2))])
            try:
                layout.label_dots(cand, marks, darkness=rng.uniform(1, 80, len(cand)))
            except ValueError as err:
                assert "marker layout" in str(err) or "nose" in str(err), err
