"""The alpha-confidence region S_n (9), its Chebyshev circles and its analysis.

* :class:`ConfidenceRegion`: the intersection of annuli, membership, adding an annulus;
* :mod:`.relaxed`: the relaxed circle of the SDP (16), its dual (17) and a fast exact path;
* :mod:`.exact`: boundary arcs, the exact Chebyshev circle, projection and farthest point;
* :mod:`.sampling`: the paper's SDP + Gaussian-sampling recoveries (faithful variants);
* :mod:`.analysis`: :func:`summarize`, everything the mission and the planners read of a region.
"""

from uavloc.region.analysis import RegionSummary, summarize
from uavloc.region.exact import (
    Arcs,
    Circle,
    arcs_of,
    area_m2,
    boundary_arcs,
    chebyshev_circle,
    farthest_point,
    is_empty,
    project,
    support_point,
)
from uavloc.region.region import ConfidenceRegion
from uavloc.region.relaxed import RelaxedCircle, relaxed_circle, relaxed_dual, relaxed_fast, relaxed_sdp
from uavloc.region.sampling import SampledPoint, extreme_point_by_sampling, project_by_sampling

__all__ = [
    "Arcs",
    "Circle",
    "ConfidenceRegion",
    "RegionSummary",
    "RelaxedCircle",
    "SampledPoint",
    "arcs_of",
    "area_m2",
    "boundary_arcs",
    "chebyshev_circle",
    "extreme_point_by_sampling",
    "farthest_point",
    "is_empty",
    "project",
    "project_by_sampling",
    "relaxed_circle",
    "relaxed_dual",
    "relaxed_fast",
    "relaxed_sdp",
    "summarize",
    "support_point",
]
