"""The alpha-confidence region S_n of (9): an intersection of ground annuli.

``S_n = {s : I_k <= |u_k - s| <= O_k, k = 1..K}`` with one annulus per waypoint ``u_k``. The region
is an immutable value of plain arrays: adding an annulus returns a new region. Its geometry
(boundary arcs, Chebyshev circle, projection) lives in :mod:`uavloc.region.exact`, and
:mod:`uavloc.region.analysis` computes it once per region for every reader.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavloc.errors import InputError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ConfidenceRegion:
    """An intersection of annuli ``I_k <= |s - u_k| <= O_k`` in the ground plane.

    Attributes
    ----------
    centers_m : numpy.ndarray, shape (K, 2)
        Annulus centres (the waypoints' ground positions), metres.
    inner_m : numpy.ndarray, shape (K,)
        Inner radii ``I_k >= 0``, metres.
    outer_m : numpy.ndarray, shape (K,)
        Outer radii ``O_k >= I_k``, metres; ``inf`` means no outer bound (confidence 1).
    """

    centers_m: FloatArray
    inner_m: FloatArray
    outer_m: FloatArray

    def __post_init__(self) -> None:
        c = np.array(self.centers_m, dtype=float).reshape(-1, 2)
        i = np.array(self.inner_m, dtype=float).reshape(-1)
        o = np.array(self.outer_m, dtype=float).reshape(-1)
        if not (len(c) == len(i) == len(o)):
            raise InputError(
                f"a region needs as many inner and outer radii as centres: got {len(c)} centres, "
                f"{len(i)} inner and {len(o)} outer radii"
            )
        if not np.all(np.isfinite(c)):
            raise InputError("annulus centres must be finite numbers")
        if np.any(np.isnan(i)) or np.any(np.isnan(o)) or np.any(np.isinf(i)):
            raise InputError("annulus radii must be numbers (NaN, or an infinite inner radius, found)")
        if np.any(i < 0) or np.any(o < 0):
            raise InputError("annulus radii must be >= 0")
        bad = np.flatnonzero(i > o)
        if bad.size:
            k = int(bad[0])
            raise InputError(f"annulus {k}: inner radius {i[k]:g} m exceeds outer radius {o[k]:g} m")
        for name, arr in (("centers_m", c), ("inner_m", i), ("outer_m", o)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    # ----------------------------------------------------------------- construction
    @classmethod
    def empty_plane(cls) -> ConfidenceRegion:
        """Return the region with no annulus: the whole plane."""
        return cls(np.zeros((0, 2)), np.zeros(0), np.zeros(0))

    @classmethod
    def from_annuli(cls, centers_m: ArrayLike, inner_m: ArrayLike, outer_m: ArrayLike) -> ConfidenceRegion:
        """Build a region from array-likes of centres and radii (validated)."""
        return cls(
            np.asarray(centers_m, dtype=float),
            np.asarray(inner_m, dtype=float),
            np.asarray(outer_m, dtype=float),
        )

    def with_annulus(self, center_m: ArrayLike, inner_m: float, outer_m: float) -> ConfidenceRegion:
        """Return the region intersected with one more annulus."""
        return self.with_annuli(np.reshape(center_m, (1, 2)), [inner_m], [outer_m])

    def with_annuli(self, centers_m: ArrayLike, inner_m: ArrayLike, outer_m: ArrayLike) -> ConfidenceRegion:
        """Return the region intersected with several more annuli."""
        return ConfidenceRegion(
            np.vstack([self.centers_m, np.reshape(np.asarray(centers_m, dtype=float), (-1, 2))]),
            np.concatenate([self.inner_m, np.ravel(inner_m)]),
            np.concatenate([self.outer_m, np.ravel(outer_m)]),
        )

    def first(self, count: int) -> ConfidenceRegion:
        """Return the region of the first ``count`` annuli (``S_n`` of a mission prefix)."""
        return ConfidenceRegion(self.centers_m[:count], self.inner_m[:count], self.outer_m[:count])

    # ----------------------------------------------------------------- basic facts
    def __len__(self) -> int:
        return len(self.inner_m)

    @property
    def is_bounded(self) -> bool:
        """True if some annulus has a finite outer radius."""
        return bool(np.any(np.isfinite(self.outer_m)))

    @cached_property
    def length_scale_m(self) -> float:
        """A length that sets the region's absolute tolerances: its largest finite size, metres."""
        finite = self.outer_m[np.isfinite(self.outer_m)]
        spread = float(np.ptp(self.centers_m, axis=0).max()) if len(self) else 0.0
        return max(float(finite.max()) if finite.size else 0.0, spread, 1.0)

    @property
    def tolerance_m(self) -> float:
        """Absolute distance tolerance used by membership and geometry: ``1e-9`` of the scale."""
        return 1e-9 * self.length_scale_m

    def contains(self, points_m: ArrayLike, tol_m: float | None = None) -> NDArray[np.bool_]:
        """Return whether each point lies in the region (vectorized).

        Parameters
        ----------
        points_m : array_like, shape (..., 2)
            Ground points, metres.
        tol_m : float, optional
            Slack on every radius, metres; defaults to :attr:`tolerance_m`. Use 0 for a strict test.
        """
        p = np.asarray(points_m, dtype=float)
        tol = self.tolerance_m if tol_m is None else tol_m
        if len(self) == 0:
            return np.ones(p.shape[:-1], dtype=bool)
        dist = np.linalg.norm(p[..., None, :] - self.centers_m, axis=-1)
        return np.all((dist >= self.inner_m - tol) & (dist <= self.outer_m + tol), axis=-1)

    def max_violation_m(self, points_m: ArrayLike) -> FloatArray:
        """Return by how much each point misses the region: 0 inside, else the worst radius gap."""
        p = np.asarray(points_m, dtype=float)
        if len(self) == 0:
            return np.zeros(p.shape[:-1])
        dist = np.linalg.norm(p[..., None, :] - self.centers_m, axis=-1)
        gap = np.maximum(self.inner_m - dist, dist - self.outer_m)
        return np.maximum(gap.max(axis=-1), 0.0)
