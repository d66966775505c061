import numpy as np
import pytest

from uavloc.errors import InputError
from uavloc.region import ConfidenceRegion, chebyshev_circle, is_empty


def test_contains_is_vectorized_and_exact_on_hand_case():
    reg = ConfidenceRegion.from_annuli([[0.0, 0.0], [4.0, 0.0]], [1.0, 0.0], [3.0, 3.0])
    pts = np.array([[2.0, 0.0], [0.5, 0.0], [-2.0, 0.0], [2.0, 2.0], [2.0, 2.3]])
    # (2,0): 2 from both; (0.5,0) inside hole; (-2,0) 6 from second; (2,2): 2.83 from both; (2,2.3): 3.05
    assert reg.contains(pts).tolist() == [True, False, False, True, False]
    grid = np.stack(np.meshgrid(np.linspace(-1, 5, 7), np.linspace(-3, 3, 5)), axis=-1)
    assert reg.contains(grid).shape == (5, 7)
    assert reg.max_violation_m(pts)[2] == pytest.approx(3.0)


def test_with_annulus_returns_new_region_and_intersects():
    reg = ConfidenceRegion.from_annuli([[0.0, 0.0]], [0.0], [3.0])
    more = reg.with_annulus([4.0, 0.0], 0.0, 3.0)
    assert len(reg) == 1 and len(more) == 2
    assert reg.contains([-2.0, 0.0]) and not more.contains([-2.0, 0.0])
    assert more.first(1).contains([-2.0, 0.0])
    with pytest.raises(ValueError):
        reg.centers_m[0, 0] = 5.0  # immutable


def test_emptiness_is_a_result():
    far = ConfidenceRegion.from_annuli([[0.0, 0.0], [10.0, 0.0]], [0.0, 0.0], [3.0, 3.0])
    assert is_empty(far) and chebyshev_circle(far) is None
    hole = ConfidenceRegion.from_annuli([[0.0, 0.0], [0.0, 0.0]], [0.0, 2.0], [1.0, 3.0])
    assert is_empty(hole)
    assert not is_empty(ConfidenceRegion.empty_plane())
    ring = ConfidenceRegion.from_annuli([[0.0, 0.0]], [2.0], [np.inf])  # alpha = 1: unbounded
    assert not is_empty(ring) and chebyshev_circle(ring).radius_m == np.inf


@pytest.mark.parametrize(
    ("centers", "inner", "outer", "fragment"),
    [
        ([[0, 0], [1, 1]], [0], [1, 1], "as many inner and outer radii as centres"),
        ([[0, 0]], [2.0], [1.0], "inner radius 2 m exceeds outer radius 1 m"),
        ([[0, 0]], [-1.0], [1.0], ">= 0"),
        ([[0, np.nan]], [0.0], [1.0], "finite"),
        ([[0, 0]], [np.nan], [1.0], "NaN"),
    ],
)
def test_bad_regions_are_rejected(centers, inner, outer, fragment):
    with pytest.raises(InputError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        ConfidenceRegion.from_annuli(centers, inner, outer)
