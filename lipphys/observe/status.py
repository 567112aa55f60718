"""Status codes of a tracked point in one view and frame (``tracks.npz`` ``status``)."""

OK, LOST, JUMP, REACQUIRED, CORRECTED, DISAGREE, UNCONFIRMED = 0, 1, 2, 3, 4, 5, 6
STATUS_NAMES = {OK: "ok", LOST: "lost (low score)", JUMP: "implausible jump",
                REACQUIRED: "re-acquired", CORRECTED: "corrected by hand",
                DISAGREE: "views disagree", UNCONFIRMED: "unconfirmed by the other view"}
#: Statuses whose position is a measurement (or a hand correction) to be used.
GOOD = (OK, REACQUIRED, CORRECTED)
