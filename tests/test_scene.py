import numpy as np

from lipphys.core.geometry import segments_blocked


def test_segments_blocked_by_a_triangle():
    tri = np.array([[[-1.0, -1, 5], [1, -1, 5], [0, 1, 5]]])
    origin = np.zeros(3)
    targets = np.array([[0, 0, 10.0], [0, 0, 4.0], [5, 5, 10.0], [0, 0, 5.1]])
    np.testing.assert_array_equal(segments_blocked(origin, targets, tri),
                                  [True, False, False, False])  # last: within the end gap
