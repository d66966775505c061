"""Figures: the paper's Fig. 2-4 for one seed, medians with spread over many seeds, the report's.

Every function writes one PNG and returns its path. Figures are built on
:class:`matplotlib.figure.Figure` directly, without pyplot: no GUI backend is chosen or needed, and
importing this module changes no global matplotlib state.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle as CirclePatch
from matplotlib.ticker import MaxNLocator

from uavloc.errors import ConfigError
from uavloc.planners import Planner, planner_class
from uavloc.region import ConfidenceRegion, RegionSummary, chebyshev_circle
from uavloc.session import MissionResult

if TYPE_CHECKING:
    from uavloc.experiments.statistics import GroupStats


def _subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float], **kwargs: object):
    """``(figure, axes)`` like ``pyplot.subplots``, on a Figure no backend or GUI owns."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kwargs)


#: Line styles of the settings or root seeds of one planner in the study figures: the colour and
#: marker say which planner, the line which of its rows.
_VARIANTS = ("-", "--", ":", "-.")
#: Values below this are drawn at it on the log scales (an error of 0 has no logarithm); the axis
#: labels say so.
FLOOR_M = 1e-3


def _save(fig: Figure, path: Path, dpi: int) -> Path:
    """Write the figure with every label and the outside legends in it (nothing clipped)."""
    fig.savefig(path, dpi=dpi, bbox_inches="tight", pad_inches=0.15)
    return path


def _legend_below(ax: Axes, ncol: int = 3, fontsize: float = 8) -> None:
    """A legend under the axes, where it hides no data."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=ncol, fontsize=fontsize, frameon=False)


def _legend_under_figure(fig: Figure, ax: Axes, ncol: int, fontsize: float = 9) -> None:
    """One legend for panels that share it, under all of them (laid out after the panels).

    An axes' own legend wider than its axes would make ``tight_layout`` squeeze that panel.
    """
    handles, labels = ax.get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0.11, 1, 1))
    # Above the bottom edge, which keeps a line free for a note (``fig.text(0.5, 0.005, ...)``).
    fig.legend(
        handles,
        labels,
        loc="lower center",
        bbox_to_anchor=(0.5, 0.035),
        ncol=ncol,
        fontsize=fontsize,
        frameon=False,
    )


def _variants(groups: Sequence[GroupStats]) -> dict[int, int]:
    """Per group (by position), which of its planner's rows it is: 0, 1, ... (the line style)."""
    seen: dict[str, int] = {}
    out = {}
    for i, g in enumerate(groups):
        out[i] = seen.get(g.planner, 0)
        seen[g.planner] = out[i] + 1
    return out


def style(scheme: str) -> tuple[str, str, str]:
    """Label, colour and marker of a scheme: those of its planner class, or a neutral style.

    The label of a planner without one, and of a name that is no planner's, is the name itself.
    """
    try:
        cls = planner_class(scheme)
    except ConfigError:
        return scheme, Planner.color, Planner.marker
    return cls.label or scheme, cls.color, cls.marker


def _shade_region(
    ax: Axes, region: ConfidenceRegion, lo: np.ndarray, hi: np.ndarray, pixels: int, alpha: float = 1.0
) -> None:
    """Shade the points of ``region`` in the window ``[lo, hi]``, on a grid of ``pixels`` a side."""
    xs, ys = np.linspace(lo[0], hi[0], pixels), np.linspace(lo[1], hi[1], pixels)
    inside = region.contains(np.stack(np.meshgrid(xs, ys), axis=-1))
    ax.imshow(
        np.where(inside, 1.0, np.nan),
        extent=(lo[0], hi[0], lo[1], hi[1]),
        origin="lower",
        cmap="Blues",
        vmin=0,
        vmax=1.6,
        alpha=alpha,
        interpolation="nearest",
    )


def _arc_in_window(center: np.ndarray, radius: float, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether some of the circle's line crosses the window ``[lo, hi]`` (so the reader sees it)."""
    c = np.asarray(center, dtype=float)
    nearest = float(np.hypot(*(np.clip(c, lo, hi) - c)))
    corners = np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]])
    farthest = float(np.max(np.hypot(*(corners - c).T)))
    return nearest <= radius <= farthest


def _region_panel(
    ax: Axes, summary: RegionSummary, waypoints: np.ndarray, target: np.ndarray, title: str
) -> None:
    region = summary.region
    rel, ex = summary.relaxed, summary.exact
    # Window: the exact circle, which holds the region, with a margin; the relaxed circle is often
    # ten times larger late in a mission, and a window around it would show the region as a dot.
    bounded = ex is not None and np.isfinite(ex.radius_m)
    if bounded:
        c, r = np.asarray(ex.center_m), ex.radius_m
    elif rel.ok and np.isfinite(rel.radius_m):
        c, r = np.asarray(rel.center_m), rel.radius_m
    else:  # empty or unbounded (confidence 1): show the waypoints and the target
        c, r = target, max(float(np.max(np.hypot(*(waypoints - target).T))), 50.0)
    # The target too, when it lies outside the region (the window keeps it in view).
    r = max(r, float(np.hypot(*(target - c))) * 1.05)
    half = 1.6 * max(r, 1e-3)
    lo, hi = c - half, c + half
    _shade_region(ax, region, lo, hi, 500, alpha=0.8)
    for u, i, o in zip(region.centers_m, region.inner_m, region.outer_m, strict=True):
        for radius in (i, o):
            if 0 < radius < np.inf:
                ax.add_patch(CirclePatch(u, radius, fill=False, lw=0.5, color="0.55"))
    if rel.ok:
        ax.add_patch(
            CirclePatch(
                rel.center_m,
                rel.radius_m,
                fill=False,
                lw=1.6,
                ls="--",
                color="tab:red",
                label=f"relaxed circle, R = {rel.radius_m:.3g} m"
                + ("" if _arc_in_window(rel.center_m, rel.radius_m, lo, hi) else " (beyond the view)"),
            )
        )
    if bounded:
        ax.add_patch(
            CirclePatch(
                ex.center_m,
                ex.radius_m,
                fill=False,
                lw=1.6,
                color="tab:blue",
                label=f"exact circle, R = {ex.radius_m:.3g} m",
            )
        )
    ax.plot(*target, marker="*", ms=13, color="gold", mec="k", ls="none", label="target $p_s$")
    ax.plot(
        *summary.estimate_m, marker="x", ms=9, mew=2, color="k", ls="none", label=r"estimate $\hat p_{proj}$"
    )
    near = waypoints[np.all((waypoints >= lo) & (waypoints <= hi), axis=1)]
    if len(near):
        # Hollow and on top: a UAV that hovers at its estimate would hide a black marker under the x.
        ax.plot(near[:, 0], near[:, 1], "^", ms=6, mfc="white", mec="k", zorder=5, label="waypoints in view")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    _legend_below(ax, ncol=2, fontsize=8)


def region_figure(result: MissionResult, path: Path, early: int = 1) -> Path:
    """Fig. 2: the region ``S_n`` with its annuli, both Chebyshev circles and the target, early and late."""
    n_init = result.scenario.num_initial
    idx_early = min(n_init - 1 + early, len(result.summaries) - 1)
    target = np.asarray(result.scenario.target_m)
    fig, axes = _subplots(1, 2, figsize=(12, 6))
    for ax, idx in zip(axes, (idx_early, len(result.summaries) - 1), strict=True):
        n = result.records[idx].n
        _region_panel(
            ax,
            result.summaries[idx],
            result.waypoints_m[: idx + 1],
            target,
            f"{style(result.scheme)[0]}: $S_{{{n}}}$ ({idx + 1} annuli)",
        )
    fig.suptitle("Confidence region, relaxed (SDP) and exact Chebyshev circles")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return _save(fig, path, 130)


def trajectories_figure(results: Sequence[MissionResult], path: Path) -> Path:
    """Fig. 3: the trajectories of all schemes over the area."""
    sc = results[0].scenario
    fig, ax = _subplots(figsize=(7.5, 7))
    n_init = sc.num_initial
    init = np.asarray(sc.initial_waypoints_m)
    ax.plot(init[:, 0], init[:, 1], "k:", marker=".", label="initial waypoints")
    for res in results:
        label, color, marker = style(res.scheme)
        w = res.waypoints_m[n_init - 1 :]
        ax.plot(w[:, 0], w[:, 1], color=color, marker=marker, ms=5, lw=1.4, label=label)
    ax.plot(*sc.target_m, marker="*", ms=16, color="gold", mec="k", ls="none", label="target")
    ax.plot(*sc.takeoff_m, marker="o", ms=9, color="k", ls="none", label="take-off $u_0$")
    ax.set_xlim(-20, sc.area_m[0] + 20)
    ax.set_ylim(-20, sc.area_m[1] + 20)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"UAV trajectories (seed {results[0].seed})")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    return _save(fig, path, 130)


def errors_figure(results: Sequence[MissionResult], path: Path) -> Path:
    """Fig. 4: worst-case errors (relaxed and exact radii) and ``|p_proj - p_s|`` per waypoint, log scale."""
    fig, axes = _subplots(1, 2, figsize=(13, 5), sharex=True)
    for res in results:
        label, color, marker = style(res.scheme)
        n = [r.n for r in res.records]
        axes[0].semilogy(
            n,
            [r.R_relaxed for r in res.records],
            color=color,
            marker=marker,
            ms=4,
            label=f"{label}: relaxed R",
        )
        axes[0].semilogy(
            n,
            [r.R_exact for r in res.records],
            color=color,
            marker=marker,
            ms=4,
            ls="--",
            mfc="none",
            label=f"{label}: exact R",
        )
        axes[1].semilogy(
            n, [max(r.err, FLOOR_M) for r in res.records], color=color, marker=marker, ms=4, label=label
        )
    axes[0].set_title("Worst-case localization error (Chebyshev radius of $S_n$)")
    axes[1].set_title(r"Estimate error $\|\hat p_{proj} - p_s\|$ (floored at 1 mm)")
    for ax in axes:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("waypoint n (n <= 0: initial waypoints)")
        ax.set_ylabel("metres (log scale)")
        ax.grid(alpha=0.3, which="both")
    _legend_below(axes[0], ncol=2, fontsize=8)
    _legend_below(axes[1], ncol=3, fontsize=8)
    fig.tight_layout()
    return _save(fig, path, 130)


def seeds_figure(
    n: np.ndarray, stats: dict[str, dict[str, np.ndarray]], path: Path, seeds: int, note: str = ""
) -> Path:
    """Medians and interquartile bands over seeds of the relaxed radius, exact radius and error.

    ``stats[scheme][quantity]`` has shape (3, len(n)): 25th percentile, median, 75th percentile
    (NaN where no seed has a value). ``note`` (e.g. how many regions were empty) is shown under
    the panels.
    """
    titles = {
        "R_relaxed": "relaxed radius (paper's metric)",
        "R_exact": "exact Chebyshev radius",
        "err": r"estimate error $\|\hat p_{proj} - p_s\|$",
    }
    fig, axes = _subplots(1, 3, figsize=(17, 5), sharex=True)
    for ax, (key, title) in zip(axes, titles.items(), strict=True):
        for scheme, per in stats.items():
            label, color, marker = style(scheme)
            q25, q50, q75 = per[key]
            # The band under the median line, which stays readable over it.
            ax.fill_between(
                n, np.maximum(q25, FLOOR_M), np.maximum(q75, FLOOR_M), color=color, alpha=0.15, lw=0, zorder=1
            )
            ax.semilogy(n, np.maximum(q50, FLOOR_M), color=color, marker=marker, ms=4, label=label, zorder=3)
        ax.set_title(f"{title}\nmedian and IQR over {seeds} seeds", fontsize=10)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("waypoint n")
        ax.set_ylabel("metres (log scale; below 1 mm drawn at 1 mm)")
        ax.grid(alpha=0.3, which="both")
    _legend_under_figure(fig, axes[0], ncol=len(stats))
    if note:
        fig.text(0.5, 0.005, note, ha="center", va="bottom", fontsize=9)
    return _save(fig, path, 130)


def _study_label(g: GroupStats) -> str:
    """A group's legend entry: the planner's label, with the group's in brackets if it has one."""
    return f"{style(g.planner)[0]} ({g.label})" if g.label else style(g.planner)[0]


def study_errors_figure(path: Path, groups: Sequence[GroupStats]) -> Path:
    """``fig_errors.png`` of the study report: per waypoint, the median and 95% bootstrap band per group.

    Of the error of ``p_proj`` and both radii; a waypoint where no episode has a value (e.g. every
    region empty) has NaN summaries and is not drawn.
    """
    fig, axes = _subplots(1, 3, figsize=(17, 5), sharex=True)
    for ax, metric, title in zip(
        axes,
        ("err", "R_exact", "R_relaxed"),
        (r"error of $\hat p_{proj}$", "exact Chebyshev radius", "relaxed radius"),
        strict=True,
    ):
        variant = _variants(groups)
        for i, g in enumerate(groups):
            per = g.summaries(metric)
            n = np.array(sorted(per))
            med = np.array([per[k].median for k in n])
            lo = np.array([per[k].ci_low for k in n])
            hi = np.array([per[k].ci_high for k in n])
            _, color, marker = style(g.planner)
            ax.fill_between(
                n, np.maximum(lo, FLOOR_M), np.maximum(hi, FLOOR_M), color=color, alpha=0.18, lw=0, zorder=1
            )
            ax.plot(
                n,
                np.maximum(med, FLOOR_M),
                color=color,
                marker=marker,
                ms=4,
                ls=_VARIANTS[variant[i] % len(_VARIANTS)],
                mfc="none" if variant[i] else color,
                label=_study_label(g),
                zorder=3,
            )
        ax.set_yscale("log", nonpositive="mask")
        ax.set_title(f"{title}: median, 95% bootstrap interval", fontsize=10)
        ax.set_xlabel("waypoint n")
        ax.set_ylabel("metres (log scale; below 1 mm drawn at 1 mm)")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(alpha=0.3, which="both")
    _legend_under_figure(fig, axes[0], ncol=min(5, len(groups)), fontsize=8)
    return _save(fig, path, 120)


def study_boxplots_figure(path: Path, groups: Sequence[GroupStats]) -> Path:
    """``fig_final_boxplots.png`` of the study report: the final error and radii per group, as boxplots."""
    # Wide enough for one label per box: the labels are set at an angle, right-aligned to their box.
    fig, axes = _subplots(1, 3, figsize=(max(17.0, 1.9 * len(groups)), 5.5))
    for ax, metric, title in zip(
        axes,
        ("err", "R_exact", "R_relaxed"),
        ("final error of p_proj", "final exact radius", "final relaxed radius"),
        strict=True,
    ):
        data = [np.asarray([v for v in g.finals[metric] if np.isfinite(v)]) for g in groups]
        # A group without a single finite value (every final region empty) gets an empty box.
        ax.boxplot([np.maximum(d, FLOOR_M) if d.size else [np.nan] for d in data], showfliers=True)
        ax.set_xticks(
            range(1, len(groups) + 1),
            [
                f"{g.planner} ({g.counts.episodes})\n{g.label}"
                if g.label
                else f"{g.planner} ({g.counts.episodes})"
                for g in groups
            ],
            rotation=40,
            ha="right",
            rotation_mode="anchor",
            fontsize=8,
        )
        ax.set_yscale("log", nonpositive="mask")
        ax.set_title(f"{title} (episodes in brackets)", fontsize=10)
        ax.set_ylabel("metres (log scale; below 1 mm drawn at 1 mm)")
        ax.grid(alpha=0.3, which="both", axis="y")
    fig.tight_layout()
    return _save(fig, path, 120)


def study_coverage_figure(path: Path, groups: Sequence[GroupStats]) -> Path:
    """``fig_coverage.png`` of the study report: the coverage of ``S_n`` per group, against ``level^K``."""
    fig, ax = _subplots(figsize=(8, 5))
    variant = _variants(groups)
    for i, g in enumerate(groups):
        n = np.array([c.n for c in g.coverage])
        _, color, marker = style(g.planner)
        ax.fill_between(
            n, [c.ci_low for c in g.coverage], [c.ci_high for c in g.coverage], color=color, alpha=0.12, lw=0
        )
        ax.plot(
            n,
            [c.coverage for c in g.coverage],
            color=color,
            marker=marker,
            ms=4,
            ls=_VARIANTS[variant[i] % len(_VARIANTS)],
            mfc="none" if variant[i] else color,
            label=_study_label(g),
        )
    first = groups[0].coverage
    ax.plot([c.n for c in first], [c.expected for c in first], "k--", lw=2, label=r"expected level$^K$")
    ax.set_xlabel("waypoint n")
    ax.set_ylabel(r"fraction of episodes with $p_s \in S_n$")
    ax.set_title(
        "Coverage of the confidence region (95% Wilson bands)\n"
        "planners of one target share its measurement noise, so their curves mostly coincide",
        fontsize=10,
    )
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.grid(alpha=0.3)
    # Beside the axes: inside, the legend of nine planners covers half the curves.
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    return _save(fig, path, 120)


def typical_tracks_figure(
    path: Path,
    tracks: Sequence[tuple[str, str, np.ndarray, ConfidenceRegion]],
    target: np.ndarray,
    area_m: tuple[float, float],
) -> Path:
    """Trajectories of planners on one episode (top) and their final regions, zoomed (bottom).

    ``tracks`` holds ``(planner, title, waypoints, final region)`` per panel; the waypoints include
    the initial ones. The zoom is centred on the target and shows every final region at one scale.
    """
    fig, axes = _subplots(2, len(tracks), figsize=(5.2 * len(tracks), 10.0), squeeze=False)
    circles = [chebyshev_circle(region) for *_, region in tracks]
    half = 1.8 * max((c.radius_m for c in circles if c is not None and np.isfinite(c.radius_m)), default=1.0)
    lo, hi = target - half, target + half
    for col, ((planner, title, waypoints, region), circle) in enumerate(zip(tracks, circles, strict=True)):
        _, color, marker = style(planner)
        top, bottom = axes[0, col], axes[1, col]
        top.plot(waypoints[:, 0], waypoints[:, 1], color=color, marker=marker, ms=5, lw=1.3)
        top.plot(*waypoints[0], marker="o", ms=8, color="k", ls="none", label="first waypoint")
        top.plot(*target, marker="*", ms=15, color="gold", mec="k", ls="none", label="target")
        top.set_xlim(-20, area_m[0] + 20)
        top.set_ylim(-20, area_m[1] + 20)
        top.set_aspect("equal")
        top.set_title(title, fontsize=10)
        top.set_xlabel("x (m)")
        top.set_ylabel("y (m)")
        top.grid(alpha=0.3)
        top.legend(loc="upper left", fontsize=8)
        _shade_region(bottom, region, lo, hi, 400)
        if circle is not None and np.isfinite(circle.radius_m):
            bottom.add_patch(
                CirclePatch(
                    circle.center_m,
                    circle.radius_m,
                    fill=False,
                    lw=1.6,
                    color=color,
                    label=f"exact circle, R = {circle.radius_m:.3g} m",
                )
            )
        bottom.plot(*target, marker="*", ms=13, color="gold", mec="k", ls="none", label="target")
        bottom.set_xlim(lo[0], hi[0])
        bottom.set_ylim(lo[1], hi[1])
        bottom.set_aspect("equal")
        zoom = "final region S_N (zoom)" if circle is not None else "final region: empty"
        bottom.set_title(zoom, fontsize=10)
        bottom.set_xlabel("x (m)")
        bottom.set_ylabel("y (m)")
        _legend_below(bottom, ncol=2, fontsize=8)
    fig.tight_layout()
    return _save(fig, path, 110)
