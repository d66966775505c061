"""``uavloc fly``: fly the online planner on a MAVLink vehicle from a companion computer."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from uavloc.errors import InputError
from uavloc.interfaces.cli.common import CommandExit, emit


def _note(line: str) -> None:
    print(f"uavloc fly: {line}", file=sys.stderr, flush=True)


def _default(path: Path | None, journal: Path | None, suffix: str) -> Path | None:
    if path is not None or journal is None:
        return path
    return (
        journal.with_suffix(suffix) if journal.suffix != suffix else journal.with_name(journal.name + suffix)
    )


def fly(
    connect: Annotated[
        str,
        typer.Option(
            help="The vehicle: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or a serial device."
        ),
    ],
    planner: Annotated[str, typer.Option(help="The online planner (exact is recommended).")],
    radar: Annotated[
        str, typer.Option(help="sim:LAT,LON (a simulated target), exec:CMD, or a plugin NAME[:ARG].")
    ],
    journal: Annotated[
        Path | None,
        typer.Option(help="Session journal: every measurement on disk; a restart resumes the mission."),
    ] = None,
    config: Annotated[
        Path | None, typer.Option(help="TOML: [scenario], [mission], [planners.NAME] and [fly] settings.")
    ] = None,
    geojson: Annotated[
        Path | None, typer.Option(help="GeoJSON of the flight and the region (default: beside the journal).")
    ] = None,
    tlog: Annotated[
        Path | None, typer.Option(help="MAVLink telemetry log, appended (default: beside the journal).")
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the session's random streams (a new mission).")] = 0,
    takeoff: Annotated[bool, typer.Option("--takeoff", help="Arm and take off if on the ground.")] = False,
    land: Annotated[bool, typer.Option("--land", help="Land where the mission ends.")] = False,
    rtl: Annotated[bool, typer.Option("--rtl", help="Return to launch when the mission ends.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing --geojson file.")] = False,
    time_scale: Annotated[
        float,
        typer.Option(help="Simulation only: run every wait this many times faster (match the simulator)."),
    ] = 1.0,
) -> None:
    """Fly the online planner on a real autopilot over MAVLink (docs/field.md, "uavloc fly").

    Connects, takes the vehicle's home as the origin, flies the scenario's initial waypoints and
    then each planned one (reposition, arrival, hover, radar samples at the reported position),
    and reports the estimate and the certified region.
    """
    from uavloc.interfaces.cli.common import check_seed
    from uavloc.interfaces.flight.radar import radar_factory
    from uavloc.interfaces.flight.settings import Clock, load_fly_config
    from uavloc.interfaces.service.journal import read_journal
    from uavloc.planners import planner_class

    check_seed("--seed", seed)
    if land and rtl:
        raise InputError("give --land or --rtl, not both")
    if planner_class(planner).knows_target:
        raise InputError(f"--planner {planner!r} needs the true target, which a flight does not know")
    clock = Clock(time_scale)
    cfg = load_fly_config(config)
    radar_of = radar_factory(radar, clock.wall_s(cfg.fly.radar_timeout_s))
    from uavloc.interfaces.flight.link import pymavlink_url

    pymavlink_url(connect)
    geojson, tlog = _default(geojson, journal, ".geojson"), _default(tlog, journal, ".tlog")
    for flag, path in (("--journal", journal), ("--geojson", geojson), ("--tlog", tlog)):
        if path is not None and path.is_dir():
            raise InputError(f"{flag} {str(path)!r} is a directory; give a file name")
    named = [p.resolve() for p in (journal, geojson, tlog) if p is not None]
    if len(set(named)) != len(named):
        raise InputError("--journal, --geojson and --tlog must be three different files")
    active = journal is not None and read_journal(journal).active
    if geojson is not None and geojson.exists() and not force:
        raise InputError(f"--geojson {str(geojson)!r} exists; give --force to overwrite it, or another file")
    if tlog is not None and tlog.exists() and tlog.stat().st_size and not active and not force:
        raise InputError(
            f"--tlog {str(tlog)!r} exists and no mission is being resumed; give --force to append to it, or "
            "another file"
        )
    if clock.time_scale != 1.0:
        _note(
            f"time scale {clock.time_scale:g}: every wait runs {clock.time_scale:g} times faster "
            "(simulation only)"
        )
    _run(connect, planner, radar_of, journal, cfg, geojson, tlog, seed, takeoff, land, rtl, clock)


def _run(connect, planner, radar_of, journal, cfg, geojson, tlog, seed, takeoff, land, rtl, clock) -> None:  # type: ignore[no-untyped-def]
    from uavloc.files import write_text_atomically
    from uavloc.geodesy import GeoOrigin
    from uavloc.interfaces.flight.faults import FlightInterrupted
    from uavloc.interfaces.flight.link import MAV_CMD_NAV_LAND, MAV_CMD_NAV_RETURN_TO_LAUNCH, VehicleLink
    from uavloc.interfaces.flight.loop import Flight
    from uavloc.interfaces.flight.report import flight_answer, flight_geojson, geojson_text
    from uavloc.interfaces.service import protocol as P
    from uavloc.session import OnlinePlanner

    def new_session(origin: GeoOrigin) -> OnlinePlanner:
        return OnlinePlanner(
            cfg.run.scenario, cfg.run.planner(planner), origin, settings=cfg.run.mission, seed=seed
        )

    st = cfg.fly
    link = VehicleLink(
        connect,
        tlog=tlog,
        heartbeat_period_s=clock.wall_s(1.0),
        source_system=st.source_system,
        source_component=st.source_component,
        autopilot=st.autopilot,
    )
    flight = Flight(link, cfg, clock, new_session, radar_of, planner, journal, takeoff, _note)
    from uavloc.kernels import geometry

    if geometry() == "compiled":  # load the region's kernels on the ground, not between waypoints
        from uavloc.region.warm import warm_kernels

        warm_kernels()
    try:
        try:
            session = flight.run()
        except FlightInterrupted as exc:
            print(f"error: {exc}", file=sys.stderr, flush=True)
            raise CommandExit(130) from None
        assert flight.origin is not None
        if geojson is not None:
            write_text_atomically(geojson, geojson_text(flight_geojson(session, flight.origin)), "--geojson")
        flight.finish()
        end = "land" if land else "rtl" if rtl else "hold"
        files = {
            k: None if v is None else str(v)
            for k, v in (("journal", journal), ("tlog", tlog), ("geojson", geojson))
        }
        emit(P.encode(flight_answer(session, flight.steps, flight.events, flight.origin, files, end)))
        if land or rtl:
            command = MAV_CMD_NAV_LAND if land else MAV_CMD_NAV_RETURN_TO_LAUNCH
            what = "--land" if land else "--rtl"
            flight.watch.command(command, lambda _: link.send_command_long(command, []), what, strict=True)
            _note(f"{what}: accepted; the mission is complete")
    finally:
        flight.close()
        link.close()
