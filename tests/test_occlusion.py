import copy

import pytest

from lipphys.core.config import ConfigError, validate_config
from lipphys.synth import occlusion
from lipphys.synth.preflight import CHECKS
from lipphys.synth.unfilmable import Unfilmable


def test_mirror_that_cannot_see_the_face_is_rejected(config):
    bad = copy.deepcopy(config)
    bad["rig"]["mirror"]["half_size_mm"] = [6.0, 6.0]  # a hand mirror: too small to show the lips
    with pytest.raises(ConfigError, match=r"cannot be filmed with seed \d+: the mirror view "
                                          r"cannot see .* another seed may be filmable"):
        validate_config(bad, checks=CHECKS)


def test_mark_hidden_for_whole_clip_is_rejected(setup, lip):
    truth, cam, mirror = setup
    t = dict(truth, occluded=truth["occluded"].copy())
    t["occluded"][:, 5, 1] = True
    with pytest.raises(Unfilmable, match=r"marks \[5\] are hidden in the mirror view in every"):
        occlusion.check_footage(t, cam, mirror, lip.markers)


def test_mark_hidden_in_the_first_frame_is_rejected(setup, lip):
    """The tracker labels the marks in frame 0: a mark hidden there (and seen later) would
    be labelled on some other dot, so the footage is refused before it is rendered."""
    truth, cam, mirror = setup
    occlusion.check_footage(truth, cam, mirror, lip.markers)  # the configured world is fine
    t = dict(truth, occluded=truth["occluded"].copy())
    t["occluded"][0, 10, 0] = True
    with pytest.raises(Unfilmable, match=r"marks \[10\] .* hidden in the first frame of the "
                                         r"direct view"):
        occlusion.check_footage(t, cam, mirror, lip.markers)
