"""The mission loop of ``uavloc fly``: a state machine from the link to the certified region.

States, in order (:attr:`Flight.state` names the current one)::

    connect -> fix -> session -> start -> for each waypoint:
        command -> arrive -> hover -> sample -> measure -> plan
    -> report

* ``connect``: the vehicle's first heartbeat; ``fix``: a 3D position fix and its home, the
  origin of the local frame (a resumed mission keeps its journal's origin);
* ``session``: a new :class:`~uavloc.session.OnlinePlanner` whose header goes to the journal, or
  the journal's active session replayed (:meth:`OnlinePlanner.replay`);
* ``start``: armed, airborne and in a guided mode (``--takeoff``: uavloc arms and takes off);
* per waypoint (the scenario's initial ones first, which give ``S_0``, then the planner's):
  one ``MAV_CMD_DO_REPOSITION`` at ``h`` above home, clipped to the area (and, for planned ones,
  to the step set); wait until the vehicle reports it is within the tolerance, at altitude and
  slow for ``settle_s``; hover ``Delta_f`` collecting its reported positions; ask the radar at
  their mean; hand the samples to the session at that reported position; journal; plan.

Every fault (:mod:`uavloc.interfaces.flight.faults` has the waits) is one line in
:attr:`Flight.events`. Nothing here arms, takes off, lands or changes the mode unless told to.
"""

from __future__ import annotations

import contextlib
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavloc.arrays import FloatArray
from uavloc.errors import InputError, os_reason
from uavloc.geodesy import GeoOrigin, to_geodetic, to_local
from uavloc.interfaces.flight.faults import FaultWatch, FlightInterrupted, FlightStop
from uavloc.interfaces.flight.journaling import JournalWriter
from uavloc.interfaces.flight.link import MAV_CMD_DO_REPOSITION, Position, VehicleLink
from uavloc.interfaces.flight.radar import (
    Radar,
    RadarContext,
    RadarError,
    RadarFactory,
    RadarRequest,
    ask_serving,
)
from uavloc.interfaces.flight.settings import Clock, FlyConfig, arrival_limit_s
from uavloc.interfaces.service.journal import Journal, read_journal
from uavloc.planners.stepset import project_to_step_set
from uavloc.session import OnlinePlanner, Proposal

#: A resumed mission's journal origin and the vehicle's home may differ by this much, metres.
MAX_HOME_SHIFT_M = 10.0
#: Wall seconds a radar may overrun ``radar_timeout_s`` before its answer is given up.
RADAR_GRACE_S = 5.0


def _to_stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


@dataclass
class StepRecord:
    """One mission step: where it was commanded, where it was measured, what it cost.

    ``seq`` is the step (its measurement's ``seq``); ``n`` the planned waypoint's index (None for
    the initial ones); ``own_ms`` uavloc's own time from the reported arrival to the next command,
    the hover and the radar left out (None for the last step); ``plan_ms`` the planner's share.
    """

    seq: int
    n: int | None
    commanded_m: list[float]
    measured_m: list[float] | None = None
    outcome: str = "measured"
    samples_used: int = 0
    status: str = "initial"
    plan_ms: float = 0.0
    own_ms: float | None = None
    timing: dict[str, float] = field(default_factory=dict)


@dataclass
class Flight:
    """One ``uavloc fly`` mission over a :class:`VehicleLink`.

    Parameters
    ----------
    link : VehicleLink
        The open connection.
    config : FlyConfig
        Scenario, mission and ``[fly]`` settings.
    clock : Clock
        Mission time (``--time-scale``).
    make_session : callable
        ``make_session(origin) -> OnlinePlanner`` for a new mission.
    radar_factory : callable
        Builds the radar once home is known.
    planner_name : str
        The planner (checked against a resumed journal).
    journal_path : Path, optional
        The session journal (resumed when it holds an active session).
    takeoff : bool
        Arm and take off if the vehicle is on the ground (never otherwise).
    note : callable
        Where progress lines go (stderr).
    """

    link: VehicleLink
    config: FlyConfig
    clock: Clock
    make_session: Callable[[GeoOrigin], OnlinePlanner]
    radar_factory: RadarFactory
    planner_name: str
    journal_path: Path | None = None
    takeoff: bool = False
    note: Callable[[str], None] = _to_stderr
    state: str = "connect"
    events: list[str] = field(default_factory=list)
    steps: list[StepRecord] = field(default_factory=list)
    session: OnlinePlanner | None = None
    origin: GeoOrigin | None = None
    resumed_measurements: int = 0

    def __post_init__(self) -> None:
        self.settings = self.config.fly
        self.scenario = self.config.run.scenario
        self.watch = FaultWatch(self.link, self.settings, self.clock, self.events, self.note)
        self._journal: JournalWriter | None = None
        self._journaled = 0
        self._radar: Radar | None = None
        self._first_step = 0
        self._last_latency: tuple[StepRecord, float] | None = None

    # ----------------------------------------------------------------- the whole flight
    def run(self) -> OnlinePlanner:
        """Fly the mission; return the session at its end (``events`` says what happened)."""
        try:
            self.state = "connect"
            self.watch.connect(self.link.url)
            self.state = "fix"
            home = self.watch.fix()
            self.state = "session"
            self._open_session(home)
            assert self.session is not None and self.origin is not None
            self._radar = self.radar_factory(
                "",
                RadarContext(
                    self.scenario, self.origin, self.session.measurement_seed, self.clock.time_scale
                ),
            )
            self.state = "start"
            self.watch.start(
                self.takeoff, self.origin.alt_m + self.scenario.altitude_m, self.scenario.altitude_m
            )
            self._fly_steps()
            self._sync()
            self.state = "report"
            return self.session
        except KeyboardInterrupt:
            where = self.watch.hold(self._hold_goal(), self.origin, self.scenario.altitude_m)
            self._sync_quietly()
            raise FlightInterrupted(f"interrupted; {where}; {self.kept()}") from None
        except FlightStop as exc:
            if exc.hold:
                self.watch.hold(self._hold_goal(), self.origin, self.scenario.altitude_m)
            self._sync_quietly()
            raise FlightStop(f"{exc.args[0]}; {self.kept()}", hold=False) from None

    def kept(self) -> str:
        """What the journal keeps, for the last line of a flight that stopped."""
        if self.session is None:
            return "nothing was flown"
        count = len(self.session.measurements)
        if self.journal_path is None:
            return f"{count} measurement(s) taken, not journaled (no --journal)"
        return (
            f"the journal {str(self.journal_path)!r} keeps {count} measurement(s); run the same command to "
            "resume the mission"
        )

    def close(self) -> None:
        """Close the radar and the journal (the link is the caller's)."""
        if self._radar is not None:
            self._radar.close()
            self._radar = None
        if self._journal is not None:
            self._journal.close()
            self._journal = None

    # ----------------------------------------------------------------- session
    def _open_session(self, home: GeoOrigin) -> None:
        contents = None
        if self.journal_path is not None:
            contents = read_journal(self.journal_path, repair=True)
            for note in contents.notes:
                self.note(note)
        if contents is not None and contents.header is not None and contents.active:
            session = OnlinePlanner.replay(contents.header, contents.events)
            if session.planner.name != self.planner_name:
                raise InputError(
                    f"the journal {str(self.journal_path)!r} holds a mission of planner "
                    f"{session.planner.name!r}, "
                    f"not {self.planner_name!r}: give the same --planner to resume it, or a new --journal"
                )
            if session.scenario.digest() != self.scenario.digest():
                raise InputError(
                    f"the journal {str(self.journal_path)!r} holds a mission of another scenario "
                    f"({session.scenario.digest()}, the --config gives {self.scenario.digest()}): give the "
                    "same "
                    "--config to resume it, or a new --journal"
                )
            seqs = [m.seq for m in session.measurements]
            if any(s is None for s in seqs):
                raise InputError(
                    f"the journal {str(self.journal_path)!r} holds a session of uavloc plan, not a flight of "
                    "uavloc fly (a measurement without seq); give a new --journal"
                )
            origin = session.origin
            if origin is None:
                raise InputError(f"the journal {str(self.journal_path)!r} holds a session without an origin")
            shift = float(np.hypot(*to_local(home.lat_deg, home.lon_deg, home.alt_m, origin)[0]))
            if shift > MAX_HOME_SHIFT_M:
                raise InputError(
                    f"the vehicle's home is {shift:.0f} m from the origin of the mission in the journal "
                    f"{str(self.journal_path)!r}: it is another mission's; give a new --journal"
                )
            self.session, self.origin = session, origin
            self._first_step = max((s for s in seqs if s is not None), default=-1) + 1
            self.resumed_measurements = len(seqs)
            self._journaled = len(session.log)
            self.note(
                f"resumed the mission of the journal {str(self.journal_path)!r}: {len(seqs)} measurement(s), "
                f"next step {self._first_step}"
            )
            for line in session.restore_notes:
                self.note(line)
        else:
            self.origin = home
            self.session = self.make_session(home)
        if self.journal_path is not None:
            self._journal = JournalWriter(Journal(self.journal_path))
            if self._journaled == 0:
                self._sync([self.session.header(), *self.session.log])

    def _sync(self, lines: list[dict[str, Any]] | None = None) -> None:
        """Append the session's new events to the journal, synced, and return when they are on disk."""
        self._start_sync(lines)
        self._await_sync()

    def _start_sync(self, lines: list[dict[str, Any]] | None = None) -> None:
        """Start appending the session's new events to the journal (synced), without waiting.

        The write runs while the planner plans (its ``fsync`` waits on the disk, not the CPU);
        :meth:`_await_sync` waits for it before the next command, so nothing is commanded before
        the measurement it follows is on disk.
        """
        assert self.session is not None
        log = self.session.log
        if lines is None:
            lines = log[self._journaled :]
        self._journaled = len(log)
        if self._journal is not None:
            self._journal.submit(lines)

    def _await_sync(self) -> float:
        """Wait until the journal holds every line submitted; the wall milliseconds waited."""
        if self._journal is None:
            return 0.0
        try:
            return self._journal.wait()
        except OSError as exc:
            raise FlightStop(f"cannot write the journal: {os_reason(exc)}") from None

    def _sync_quietly(self) -> None:
        """On the way out of a stopped flight: whatever the session holds goes to the journal, if it can."""
        if self.session is None:
            return
        with contextlib.suppress(FlightStop, KeyboardInterrupt):
            self._sync()

    def finish(self) -> None:
        """Close the session in the journal (a ``stop`` line): a new run starts a new mission."""
        self._sync()
        if self._journal is not None:
            try:
                self._journal.submit([{"op": "stop"}])
                self._journal.wait()
            except OSError as exc:
                raise FlightStop(
                    f"cannot write the journal's stop line: {os_reason(exc)}", hold=False
                ) from None

    # ----------------------------------------------------------------- the waypoints
    def _fly_steps(self) -> None:
        sc, session = self.scenario, self.session
        assert session is not None
        n_init = sc.num_initial
        total = n_init + sc.num_waypoints
        for k in range(self._first_step, total):
            proposal: Proposal | None = None
            if k < n_init:
                self.state = "command"
                target = self._clip(np.asarray(sc.initial_waypoints_m[k], dtype=float), planned=False)
            else:
                if not session.measurements:
                    raise FlightStop("no initial waypoint was measured, so there is no S_0 to plan from")
                self.state = "plan"
                proposal = session.next_waypoint()
                if self._last_latency is not None:  # the planner's share of the last step's latency
                    self._last_latency[0].timing["next_plan_ms"] = proposal.solve_s * 1e3
                for warning in proposal.warnings:
                    self._event(f"waypoint {proposal.n}: the planner warned: {warning}")
                # The ``next`` line goes to the journal with the next measurement: a replay plans
                # the same waypoint again from the same streams, so it need not be on disk first.
                target = self._clip(proposal.waypoint_m, planned=True)
            self.steps.append(self._visit(k, target, proposal))
            if k >= n_init - 1 and session.stop_reason == "reached":
                self._event(
                    f"the certified exact radius is at most stop_at_radius_m = "
                    f"{session.settings.stop_at_radius_m:g} m after {len(session.measurements)} "
                    "measurements: the mission ends here"
                )
                break

    def _clip(self, point_m: FloatArray, planned: bool) -> FloatArray:
        """The commanded point: in the area, and for a planned one in the step set of the last measurement."""
        assert self.session is not None
        lx, ly = self.scenario.area_m
        clipped = np.clip(point_m, [0.0, 0.0], [lx, ly])
        here = self.session.position_m
        if planned and here is not None:
            clipped = project_to_step_set(clipped, here, self.scenario)
        off = float(np.hypot(*(clipped - point_m)))
        if off > 1e-6:
            self.events.append(
                f"the waypoint ({point_m[0]:.1f}, {point_m[1]:.1f}) m was clipped by {off:.1f} m to "
                f"({clipped[0]:.1f}, {clipped[1]:.1f}) m, inside the area and the step set"
            )
            self.note(self.events[-1])
        return np.asarray(clipped, dtype=float)

    def _hold_goal(self) -> FloatArray | None:
        p = self.link.position
        if p is None or self.origin is None:
            return None
        lx, ly = self.scenario.area_m
        here = to_local(p.lat_deg, p.lon_deg, p.alt_m, self.origin)[0]
        return np.clip(here, [0.0, 0.0], [lx, ly])

    def _command(self, goal_m: FloatArray, what: str) -> bool:
        """Reposition to ``goal_m`` at ``h`` above home; False if the link or the mode broke meanwhile."""
        assert self.origin is not None
        lat, lon, _ = to_geodetic(goal_m, self.scenario.altitude_m, self.origin)
        alt = self.origin.alt_m + self.scenario.altitude_m  # never below the scenario's altitude
        speed = self.scenario.max_speed_mps

        waited_ms = self._await_sync()  # the last measurement is on disk before the vehicle moves on
        if self._last_latency is not None:
            timing = self._last_latency[0].timing
            timing["journal_wait_ms"] = waited_ms
            timing["journal_ms"] = 0.0 if self._journal is None else self._journal.write_ms

        def send(attempt: int) -> None:
            self.link.send_command_int(MAV_CMD_DO_REPOSITION, [speed, 0, 0, math.nan], lat[0], lon[0], alt)
            if self._last_latency is not None and attempt == 0:
                record, start = self._last_latency
                before = record.timing.get("detect_ms", 0.0) + record.timing.get("request_ms", 0.0)
                record.own_ms = (Clock.now() - start) * 1e3 + before
                self._last_latency = None

        return self.watch.command(MAV_CMD_DO_REPOSITION, send, what)

    def _visit(self, k: int, target: FloatArray, proposal: Proposal | None) -> StepRecord:
        """Command, arrive, hover, sample and measure step ``k`` (the faults' rules inside)."""
        assert self.session is not None and self.origin is not None and self._radar is not None
        sc, st = self.scenario, self.settings
        n = None if proposal is None else proposal.n
        label = f"initial waypoint {k + 1}" if proposal is None else f"waypoint {n}"
        record = StepRecord(k, n, [float(v) for v in target])
        if proposal is not None:
            record.status, record.plan_ms = proposal.status, proposal.solve_s * 1e3
        goal, measure_here, attempt = target, False, 0
        while True:
            self.state = "command"
            self.watch.ready(label)
            if not self._command(goal, f"the reposition to {label}"):
                continue
            self.state = "arrive"
            if not measure_here:
                leg = self._distance_m(goal)
                limit = self.clock.wall_s(arrival_limit_s(st, leg, sc.max_speed_mps))
                got = self.watch.arrive(goal, self.origin, sc.altitude_m, limit)
                if got == "broken":
                    continue
                if got == "timeout":
                    if st.unreached == "skip":
                        self._event(
                            f"{label} was not reached within {self.clock.mission_s(limit):.0f} s; skipped"
                        )
                        record.outcome = "skipped"
                        return record
                    self._event(
                        f"{label} was not reached within {self.clock.mission_s(limit):.0f} s; measured "
                        "where the "
                        "vehicle holds"
                    )
                    hold = self._hold_goal()
                    goal, measure_here = (goal if hold is None else hold), True
                    continue
            arrived_s = self.watch.arrived_s
            self.state = "hover"
            hover_start = Clock.now()
            positions = self.watch.hover(self.clock.wall_s(sc.flight_time_s))
            if positions is None:
                continue
            hover_end = Clock.now()
            self.state = "sample"
            u, request = self._request(k, attempt, positions)
            radar_start = Clock.now()
            try:
                samples = self._ask_radar(request)
                why = ""
            except RadarError as exc:
                samples, why = [], str(exc)
            radar_s = Clock.now() - radar_start
            self.state = "measure"
            sampled = radar_start + radar_s
            result = self.session.add_measurement(u, samples, seq=k) if not why else None
            if result is None or not result.accepted:
                if result is not None:
                    why = "; ".join(result.warnings) or "the measurement was rejected"
                attempt += 1
                if attempt > st.radar_retries:
                    raise FlightStop(f"{label}: the radar failed {attempt} time(s) in a row ({why})")
                self._event(f"{label}: the radar failed ({why}); hovering to sample again")
                continue
            for warning in result.warnings:
                self.note(f"{label}: {warning}")
            measured = Clock.now()
            self._start_sync()
            record.measured_m = [float(v) for v in u]
            record.samples_used = result.samples_used
            detect_ms = 0.0 if arrived_s is None or measure_here else (hover_start - arrived_s) * 1e3
            record.timing = {
                "detect_ms": detect_ms,
                "request_ms": (radar_start - hover_end) * 1e3,
                "radar_ms": radar_s * 1e3,
                "measure_ms": (measured - sampled) * 1e3,
            }
            self._last_latency = (record, sampled)
            self.note(
                f"{label}: measured at ({u[0]:.1f}, {u[1]:.1f}) m, {result.samples_used} samples, "
                f"{len(self.session.measurements)} measurement(s)"
            )
            return record

    def _ask_radar(self, request: RadarRequest) -> list[float]:
        """The radar's samples, the link served meanwhile (:func:`~.radar.ask_serving`)."""
        assert self._radar is not None
        limit = self.clock.wall_s(self.settings.radar_timeout_s) + RADAR_GRACE_S
        return ask_serving(self._radar, request, self.link.wait, limit, self.settings.radar_timeout_s)

    def _distance_m(self, goal_m: FloatArray) -> float:
        here = self._hold_goal()
        return math.inf if here is None else float(np.hypot(*(goal_m - here)))

    def _request(self, k: int, attempt: int, positions: list[Position]) -> tuple[FloatArray, RadarRequest]:
        """The mean reported position of the hover, in local metres, and the radar's request."""
        assert self.origin is not None
        lat = float(np.mean([p.lat_deg for p in positions]))
        lon = float(np.mean([p.lon_deg for p in positions]))
        alt = float(np.mean([p.alt_m for p in positions]))
        u = to_local(lat, lon, alt, self.origin)[0]
        req = RadarRequest(
            k,
            attempt,
            lat,
            lon,
            alt,
            (float(u[0]), float(u[1])),
            self.scenario.samples_per_waypoint,
            self.scenario.flight_time_s,
        )
        return u, req

    def _event(self, line: str) -> None:
        self.events.append(line)
        self.note(line)
