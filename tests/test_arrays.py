"""The small array helpers of throwplan._arrays against numpy."""

import numpy as np
import pytest

from throwplan._arrays import cross


@pytest.mark.parametrize("shapes", [((3,), (3,)), ((500, 3), (3,)), ((3,), (500, 3)),
                                    ((500, 3), (500, 3)), ((4, 5, 3), (5, 3))])
def test_cross_equals_numpy_bitwise_on_random_vectors(shapes):
    rng = np.random.default_rng(len(shapes[0]) * 10 + len(shapes[1]))
    a, b = rng.normal(size=shapes[0]) * 1e3, rng.normal(size=shapes[1])
    np.testing.assert_array_equal(cross(a, b), np.cross(a, b))


def test_cross_takes_lists_and_gives_the_right_handed_basis():
    np.testing.assert_array_equal(cross([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0])
