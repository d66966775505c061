"""One online planning session: measurements in, the next waypoint out (Sec. IV).

:class:`OnlinePlanner` holds everything a session knows: the accepted measurements (waypoint,
samples, ``seq``), the region ``S_n`` and the :class:`~uavloc.region.RegionSummary` of every
region so far, the range statistics, the planner and its random streams. The simulated missions
(:func:`uavloc.session.mission.fly`) and the field path (``uavloc plan``) both drive it, so there is one
loop. Every rule that screens field data lives here or in :mod:`uavloc.session.intake`, each documented in
``docs/field.md``:

* samples that are NaN, infinite, negative or physically impossible (outside
  ``[h - 6 sigma(h), D_max + 6 sigma(D_max)]``, ``D_max`` the slant range from the waypoint to the
  farthest corner of the area) are dropped with a warning; with fewer than
  :data:`MIN_SAMPLES` left the measurement is rejected;
* a repeated ``seq`` is ignored; an out-of-order ``seq`` is accepted (the region does not depend
  on order), and the UAV is taken to be at the measurement with the highest ``seq``;
* a measurement taken more than ``position_tolerance_m`` from the proposed waypoint is used at the
  position it was taken at, with a warning;
* a region tolerant by choice (``MissionSettings.tolerate`` or ``miss_rate_bound``) holds the
  points inside at least ``K - q`` of the ``K`` annuli, ``q`` from the settings at each ``K``;
* an empty region is repaired, when ``MissionSettings.repair_empty`` is on, by tolerating the
  fewest misses that leave it non-empty (the repair's ``q`` never decreases);
* a planner failure of any kind gives a hover at the current position (the fallback plan of
  :meth:`~uavloc.planners.Planner.choose`) and a warning.

Randomness: one seed gives a ``SeedSequence`` with three children, for the measurements (used only
by a simulator, :attr:`OnlinePlanner.measurement_seed`), the estimator and the planner, as the
simulated missions always had. Replaying a session's log (:meth:`OnlinePlanner.replay`) therefore
rebuilds its state exactly, planner streams included: that is how ``save``/``load`` and the
journal of ``uavloc plan`` work (:mod:`uavloc.session.log`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from uavloc.arrays import FloatArray
from uavloc.errors import ConfigError, InputError
from uavloc.estimation import RangeStats, ml_estimate
from uavloc.geodesy import GeoOrigin
from uavloc.planners.base import Observation, Planner
from uavloc.region import ConfidenceRegion, RegionSummary, summarize
from uavloc.region.arcs import Arcs, add_annulus, boundary_arcs
from uavloc.region.queries import farthest_point
from uavloc.scenario import Scenario
from uavloc.sensing import interval
from uavloc.session.intake import MIN_SAMPLES, as_point, as_samples, order_key, screen_samples
from uavloc.session.log import SessionSpec, header_line, read_header, read_log, write_log
from uavloc.session.records import Measurement, MeasurementResult, Proposal, SessionEstimate
from uavloc.session.repair import checkpoint, raise_misses
from uavloc.session.repair import restore as restore_repair
from uavloc.session.replay import replay_events
from uavloc.session.settings import FIELD_SETTINGS, MissionSettings
from uavloc.session.steps import (
    check_time_limit,
    choose_within,
    fresh_planner,
    reset_planner,
    spawn_children,
    step_seed,
    stream_state,
)
from uavloc.validation import number_problem, short_repr

#: Most measurements one session accepts (the exact geometry of a repaired region is O(K^2)).
MAX_MEASUREMENTS = 1_000


class OnlinePlanner:
    """The whole state of one planning session.

    Parameters
    ----------
    scenario : Scenario
        The mission's parameters (``h``, ``M``, ``alpha``, the area, the step bound ...). Its
        ``target_m`` is read only by planners that know the target.
    planner : Planner
        Chooses the waypoints; it is reset here with the session's planner stream.
    origin : GeoOrigin, optional
        WGS84 position of the local origin, kept with the session for geodetic answers and exports.
    settings : MissionSettings, optional
        How each region is analysed; :data:`FIELD_SETTINGS` (repair on) by default.
    seed : int or numpy.random.SeedSequence
        Root of the session's random streams; the same seed and measurements give the same session.
    position_tolerance_m : float
        A measurement taken farther than this from the proposed waypoint gets a warning.
    planner_time_limit_s : float, optional
        Longest a planning step may take; when it expires the session hovers and goes on with a
        fresh planner (:mod:`uavloc.session.steps`). None (the default): no limit, and the planner
        runs in the calling thread.
    """

    def __init__(
        self,
        scenario: Scenario,
        planner: Planner,
        origin: GeoOrigin | None = None,
        *,
        settings: MissionSettings | None = None,
        seed: int | np.random.SeedSequence = 0,
        position_tolerance_m: float = 5.0,
        planner_time_limit_s: float | None = None,
    ) -> None:
        if number_problem(position_tolerance_m) or position_tolerance_m < 0:
            raise ConfigError(
                f"position_tolerance_m = {short_repr(position_tolerance_m)} must be a finite number >= 0"
            )
        self.scenario = scenario
        self.planner = planner
        self.origin = origin
        self.settings = settings if settings is not None else FIELD_SETTINGS
        self.settings.check_scenario(scenario)
        self.position_tolerance_m = float(position_tolerance_m)
        #: The per-step time limit of the planner, seconds (None: none; ``session.steps``).
        self.planner_time_limit_s = check_time_limit(planner_time_limit_s)
        root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        #: The root of the session's random streams, as it was at the start (a session log records
        #: it; a copy, so that a caller spawning from ``seed`` later changes nothing here).
        self.seed_sequence = np.random.SeedSequence(
            root.entropy,
            spawn_key=root.spawn_key,
            pool_size=root.pool_size,
            n_children_spawned=root.n_children_spawned,
        )
        meas_ss, est_ss, plan_ss = spawn_children(root, 3)
        #: The measurement stream of the session's seed, for a simulator measuring for it.
        self.measurement_seed: np.random.SeedSequence = meas_ss
        #: The planner stream's seed: the planner is reset with ``default_rng(planner_seed)``.
        self.planner_seed: np.random.SeedSequence = plan_ss
        self._est_rng = np.random.default_rng(est_ss)
        self._plan_seed = plan_ss
        reset_planner(planner, scenario, np.random.default_rng(plan_ss))

        self._annuli = ConfidenceRegion.empty_plane()  # every annulus, membership rule of (9)
        self._arcs: Arcs = boundary_arcs(self._annuli)  # arcs of the reported region
        self._misses = 0  # q of the reported region
        self._repaired = 0  # the least q the empty-region repair has reached
        self._measurements: list[Measurement] = []
        self._summaries: list[RegionSummary] = []
        self._estimate = np.asarray(scenario.takeoff_m, dtype=float)
        self._latest_seq = -1
        self._proposal: Proposal | None = None
        self._pending_m: FloatArray | None = None  # the last proposal, until a measurement arrives
        self._initial_count: int | None = None
        self._ml: FloatArray | None = None
        self._log: list[dict[str, Any]] = []
        self._latest: Measurement | None = None  # the latest measurement in flight order
        self._saved_repair: Any = None  # while replaying a measure event: its repair checkpoint

    # ----------------------------------------------------------------- state
    @property
    def measurements(self) -> tuple[Measurement, ...]:
        """The accepted measurements, in arrival order."""
        return tuple(self._measurements)

    @property
    def summaries(self) -> list[RegionSummary]:
        """The summary of the region after each accepted measurement, in arrival order."""
        return list(self._summaries)

    @property
    def summary(self) -> RegionSummary | None:
        """The current region's summary (None before the first measurement)."""
        return self._summaries[-1] if self._summaries else None

    @property
    def misses_tolerated(self) -> int:
        """``q``, the misses the reported region tolerates (0 unless tolerant or repaired)."""
        return self._misses

    @property
    def coverage(self) -> float:
        """A lower bound on the probability that the reported region holds the target.

        ``level ** K`` for ``S_n`` (with or without the repair, which only adds points); for a
        region tolerant by choice, ``Pr(at most q of the K intervals miss)`` with per-interval miss
        bound ``(1 - level) + e``; with ``joint_confidence``, the anytime bound of the spending
        schedule, valid at any stopping time (:attr:`guarantee`, :meth:`MissionSettings.coverage`).
        """
        return self.settings.coverage(self.scenario, len(self._measurements))

    @property
    def interval_miss_bound(self) -> float:
        """``b``, the bound on the latest interval's miss probability the coverage statement assumes."""
        count = max(len(self._measurements), 1)
        return self.settings.miss_probabilities(self.scenario, count)[-1]

    def outliers(self) -> tuple[int, ...]:
        """The annuli (arrival order, from 0) that do not contain the estimate ``p_proj``.

        In a tolerant region these are the likely NLoS waypoints: the estimate lies in the region,
        so it misses at most ``q`` of them.
        """
        s = self.summary
        return () if s is None or s.empty else self._annuli.missed_by(s.estimate_m)

    @property
    def guarantee(self) -> str:
        """One sentence stating what :attr:`coverage` means."""
        return self.settings.guarantee(self.scenario)

    @property
    def stop_reason(self) -> str | None:
        """Why the mission ends here, with ``stop_at_radius_m`` set: ``"reached"`` or ``"cap"``.

        ``"reached"`` once the region's certified exact Chebyshev radius is at most
        ``stop_at_radius_m``; ``"cap"`` once ``num_waypoints`` waypoints were flown after the
        initial ones. None while the mission goes on, and always without a stop rule.
        """
        st = self.settings
        if st.stop_at_radius_m is None or not self._summaries:
            return None
        exact = self._summaries[-1].exact
        if exact is not None and not self._summaries[-1].empty and st.reached(exact.radius_m):
            return "reached"
        initial = self._initial_count if self._initial_count is not None else self.scenario.num_initial
        if len(self._measurements) - initial >= self.scenario.num_waypoints:
            return "cap"
        return None

    @property
    def log(self) -> list[dict[str, Any]]:
        """The session's events since the header (accepted measurements, planner calls)."""
        return list(self._log)

    @property
    def position_m(self) -> FloatArray | None:
        """Where the UAV is: the latest measurement in flight order (None before any)."""
        if not self._measurements:
            return None
        return self._latest.waypoint_m.copy()

    def range_stats(self) -> RangeStats:
        """Sample mean, deviation and count of every accepted measurement (arrival order)."""
        ms = self._measurements
        return RangeStats(
            np.array([m.waypoint_m for m in ms]).reshape(len(ms), 2),
            np.array([float(m.interval.mean_m) for m in ms]),
            np.array([float(m.interval.std_m) for m in ms]),
            np.array([len(m.samples_m) for m in ms], dtype=int),
        )

    # ----------------------------------------------------------------- measurements
    def add_measurement(
        self, waypoint: ArrayLike, ranges: ArrayLike, seq: int | None = None
    ) -> MeasurementResult:
        """Screen one measurement and, if usable, add its annulus to the region.

        Parameters
        ----------
        waypoint : array_like, shape (2,)
            Ground position (metres east, north) where the samples were taken.
        ranges : array_like, shape (M,)
            Slant-range samples, metres; NaN marks a missing sample.
        seq : int, optional
            The client's sequence number (>= 0); a repeated one is ignored.

        Raises
        ------
        InputError
            The waypoint or samples are malformed, or a limit is exceeded.
        """
        u = as_point(waypoint, "waypoint")
        if seq is not None and (isinstance(seq, bool) or not isinstance(seq, (int, np.integer)) or seq < 0):
            raise InputError(f"seq must be an integer >= 0, got {short_repr(seq)}")
        seq = None if seq is None else int(seq)
        samples = as_samples(ranges)
        if seq is not None and any(m.seq == seq for m in self._measurements):
            return MeasurementResult(
                False, u, seq, 0, 0, (f"seq {seq} was already accepted; this repeat is ignored",)
            )
        if len(self._measurements) >= MAX_MEASUREMENTS:
            raise InputError(
                f"the session already holds {MAX_MEASUREMENTS} measurements, the most it accepts; "
                "stop it and start a new one"
            )
        kept, warnings = screen_samples(samples, u, self.scenario)
        dropped = len(samples) - len(kept)
        if len(kept) < MIN_SAMPLES:
            warnings.append(
                f"measurement rejected: {len(kept)} usable sample(s) left, at least {MIN_SAMPLES} needed"
            )
            return MeasurementResult(False, u, seq, len(kept), dropped, tuple(warnings))
        if self._pending_m is not None:
            off = float(np.hypot(*(u - self._pending_m)))
            if off > self.position_tolerance_m:
                warnings.append(
                    f"measured at ({u[0]:.1f}, {u[1]:.1f}) m, {off:.1f} m from the proposed waypoint "
                    f"({self._pending_m[0]:.1f}, {self._pending_m[1]:.1f}) m; the measured position is used"
                )
        lx, ly = self.scenario.area_m
        if not (0.0 <= u[0] <= lx and 0.0 <= u[1] <= ly):
            warnings.append(
                f"measured at ({u[0]:.1f}, {u[1]:.1f}) m, outside the area [0, {lx:g}] x [0, {ly:g}] m"
            )
        sc, st = self.scenario, self.settings
        ci = interval(kept, sc.altitude_m, st.interval_level(sc, len(self._measurements) + 1), st.interval)
        inner, outer = float(ci.inner_m), float(ci.outer_m)
        annuli = self._annuli.with_annulus(u, inner, outer)
        chosen = st.misses_for(sc, len(annuli))  # the misses tolerated by choice (0 for S_n)
        misses = max(chosen, self._repaired)
        if misses == self._misses and (misses == 0 or misses == self._repaired):
            # From the arcs of S_{n-1}, O(K). After a repair to q misses, no point misses fewer
            # than q (that is why q was raised, and more annuli only add misses), so the region
            # with one more annulus is again the old one intersected with it: the same update.
            arcs = add_annulus(self._arcs, u, inner, outer, lower_level_empty=misses > 0)
        else:  # the tolerance by choice changed with K, or it exceeds the repair's: a new sweep
            arcs = boundary_arcs(annuli.tolerating(misses))
        raised = arcs.empty and st.repair_empty
        if raised:
            if self._saved_repair is not None:  # a replay: the live session's sweep, from its log
                arcs, misses = restore_repair(annuli, self._saved_repair, misses, "the repair")
            else:
                arcs, misses = raise_misses(annuli, misses + 1)
            warnings.append(
                f"the region became empty: at least {misses} interval(s) missed their range; the "
                f"region now holds the points that miss at most {misses} of the {len(annuli)} annuli"
            )
            self._repaired = misses
        self._misses = misses
        summary = summarize(
            arcs,
            self._est_rng,
            self._estimate,
            estimator=st.estimator,
            projection_samples=st.projection_samples,
            relaxed_method=st.relaxed_method,
            solver_path=st.solver_path,
        )
        order = order_key(seq, self._latest_seq, len(self._measurements))
        if seq is not None:
            self._latest_seq = max(self._latest_seq, seq)
        self._measurements.append(Measurement(u, kept, seq, ci, order))
        if self._latest is None or order >= self._latest.order:  # the UAV's position, in flight order
            self._latest = self._measurements[-1]
        self._annuli, self._arcs = annuli, arcs
        self._summaries.append(summary)
        self._estimate = summary.estimate_m
        self._proposal, self._pending_m, self._ml = None, None, None
        event = {"op": "measure", "seq": seq, "waypoint": u.tolist(), "ranges": kept.tolist()}
        if raised:
            event["repair"] = checkpoint(arcs, self._misses)
        self._log.append(event)
        return MeasurementResult(True, u, seq, len(kept), dropped, tuple(warnings), ci, summary)

    # ----------------------------------------------------------------- planning
    def next_waypoint(self) -> Proposal:
        """The next waypoint; asked again with no new measurement, the same one (no new planning).

        The planner sees the accepted measurements; its ``previous_m`` is where the UAV is (the
        latest measurement in flight order). A planner that fails in any way gives a hover there.

        Raises
        ------
        InputError
            No measurement has been accepted yet.
        """
        if self._proposal is not None:
            return dataclasses.replace(self._proposal, repeated=True)
        if not self._measurements:
            raise InputError("no measurement yet: send the initial measurements before asking for a waypoint")
        n, obs = self._observation()
        plan, timed_out = choose_within(self.planner, obs, self.planner_time_limit_s)
        if timed_out:  # the stale instance may still run: the session goes on with a new one
            self.planner = fresh_planner(self.planner, self.scenario, step_seed(self._plan_seed, n))
        return self._propose(
            n, plan.waypoint_m, plan.status, plan.iterations, plan.objective, plan.solve_s, timed_out
        )

    def _observation(self) -> tuple[int, Observation]:
        """The index ``n`` of the waypoint to plan and what its planner sees."""
        if self._initial_count is None:
            self._initial_count = len(self._measurements)
        obs = self.observation()
        return obs.n, obs

    def _propose(
        self,
        n: int,
        waypoint_m: FloatArray,
        status: str,
        iterations: int,
        objective: tuple[float, ...],
        solve_s: float,
        replaced: bool,
    ) -> Proposal:
        """Record the step's proposal (and, in the log, the planner's stream after it)."""
        here = self._latest.waypoint_m
        warnings: list[str] = []
        if n > self.scenario.num_waypoints:
            warnings.append(
                f"waypoint {n} is beyond the scenario's num_waypoints = {self.scenario.num_waypoints}"
            )
        if status.startswith("fallback"):
            what = (
                "hovering at the current position"
                if np.array_equal(waypoint_m, here)
                else ("flying the planner's fallback waypoint")
            )
            warnings.append(f"the planner failed ({status}); {what}")
        if replaced:
            warnings.append("the planner goes on as a new instance: the timed-out one is abandoned")
        waypoint = np.array(waypoint_m, dtype=float)
        proposal = Proposal(waypoint, n, status, int(iterations), objective, solve_s, tuple(warnings))
        self._proposal, self._pending_m = proposal, waypoint
        event: dict[str, Any] = {"op": "next", "waypoint": waypoint.tolist(), "status": status}
        event["iterations"] = int(iterations)
        event["rng"] = stream_state(self.planner)
        if replaced:
            event["replaced"] = True
        self._log.append(event)
        return proposal

    def observation(self) -> Observation:
        """What the planner is shown when it is next asked for a waypoint (:meth:`next_waypoint`).

        The accepted measurements in flight order, the current region and every earlier one, and
        the range statistics. Before the first proposal every measurement counts as an initial
        one, so ``n`` is 1. Other drivers of a session (a Gymnasium environment) read it to show a
        policy exactly what a planner sees.

        Raises
        ------
        InputError
            No measurement has been accepted yet.
        """
        if not self._measurements:
            raise InputError("no measurement yet: send the initial measurements before asking for a waypoint")
        initial = len(self._measurements) if self._initial_count is None else self._initial_count
        flight = sorted(self._measurements, key=lambda m: m.order)
        return Observation(
            len(self._measurements) - initial + 1,
            np.array([m.waypoint_m for m in flight]),
            self._summaries[-1],
            tuple(self._summaries),
            self.settings.planning_scenario(self.scenario, len(self._measurements) + 1),
            self.range_stats(),
            self.settings.stop_at_radius_m,
        )

    # ----------------------------------------------------------------- estimates
    def ml_estimate(self) -> FloatArray:
        """The maximum-likelihood estimate from every accepted sample (cached until the next one)."""
        if not self._measurements:
            raise InputError("no measurement yet: the estimate needs at least one")
        if self._ml is None:
            self._ml = ml_estimate(
                self.range_stats(),
                self.scenario,
                solver_path=self.settings.solver_path,
                loss=self.settings.robust_loss,
            )
        return self._ml.copy()

    def estimate(self) -> SessionEstimate:
        """``p_proj``, the ML estimate, the relaxed and exact circles, and the nominal coverage."""
        s = self.summary
        if s is None:
            raise InputError("no measurement yet: the estimate needs at least one")
        ml = self.ml_estimate()

        def reach(point: FloatArray) -> float:
            far = farthest_point(s.arcs, point)
            return math.nan if far is None else float(far[1])

        return SessionEstimate(
            s.estimate_m.copy(),
            reach(s.estimate_m),
            s.estimate_status,
            ml,
            reach(ml),
            s.relaxed,
            s.exact,
            self.coverage,
            self._misses,
            s.empty,
            len(self._measurements),
            self.outliers(),
            self.interval_miss_bound,
        )

    # ----------------------------------------------------------------- persistence
    def header(self) -> dict[str, Any]:
        """The first line of the session's log: everything needed to build it again."""
        return header_line(
            SessionSpec(
                self.scenario,
                self.planner,
                self.origin,
                self.settings,
                self.seed_sequence,
                self.position_tolerance_m,
                self.planner_time_limit_s,
            )
        )

    def save(self, path: str | Path) -> None:
        """Write the session's log (its header, then one line per event) to ``path``, atomically."""
        write_log(path, [self.header(), *self._log])

    @classmethod
    def load(cls, path: str | Path, planner: Planner | None = None) -> OnlinePlanner:
        """Rebuild a saved session by replaying its log (see :meth:`replay`)."""
        header, events, notes = read_log(path)
        session = cls.replay(header, events, planner)
        session.restore_notes = (*notes, *session.restore_notes)
        return session

    @classmethod
    def replay(
        cls, header: Mapping[str, Any], events: Iterable[Mapping[str, Any]], planner: Planner | None = None
    ) -> OnlinePlanner:
        """Build the session of ``header`` and replay ``events`` on it: the same state, exactly.

        ``planner`` replaces the registered planner of the header's name (it must have that name).
        A replayed ``next`` whose waypoint differs from the logged one is reported in
        :attr:`restore_notes`; it can only differ if the software changed in between.
        """
        session = cls.from_header(header, planner)
        session.restore_notes = replay_events(session, events)
        return session

    @classmethod
    def from_header(cls, header: Mapping[str, Any], planner: Planner | None = None) -> OnlinePlanner:
        """A new session from a log header (:meth:`header`), before any event."""
        spec = read_header(header, planner)
        return cls(
            spec.scenario,
            spec.planner,
            spec.origin,
            settings=spec.settings,
            seed=spec.seed,
            position_tolerance_m=spec.position_tolerance_m,
            planner_time_limit_s=spec.planner_time_limit_s,
        )

    #: Notes from restoring the session (a torn last line, a replay that diverged).
    restore_notes: tuple[str, ...] = ()
