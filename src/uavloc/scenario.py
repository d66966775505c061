"""The simulation scenario: Table I of the paper, with units, derived values and TOML in/out.

Every parameter of the paper's Sec. V lives in :class:`Scenario`; ``Scenario.paper()`` is Table I.
Each field declares its type, bounds and unit (:mod:`uavloc.validation`), and a new scenario is
validated: a bad value raises :class:`~uavloc.errors.ScenarioError` whose one-line message names
the field, the value and its allowed range.

Decisions where the paper is silent (see ``docs/decisions.md``):

* The paper gives only the last of the ``N_init = 3`` predefined initial waypoints, ``u0 = (0, 50)``.
  We use ``(100, 0) -> (100, 100) -> (0, 50)``: non-collinear (so ``S_0`` has no mirror image),
  inside the area, and each leg shorter than the step bound ``V_max * Delta_f = 120 m``.
* The two-sided interval (8) uses the t quantile at ``(1 + level) / 2`` with ``M - 1`` degrees of
  freedom, where the paper writes ``t_{1-alpha}``.
* ``coverage = "per_interval"`` (the paper) gives each interval level ``alpha``; ``"joint"`` gives
  each of the ``K`` intervals level ``alpha ** (1 / K)`` so that the whole region covers the target
  with probability ``alpha``.

The error-model fields (``nlos_probability``, ``nlos_bias_mean_m``, ``noise_dof``) describe what
the paper's model leaves out: waypoints whose direct path is blocked, and heavy-tailed samples.
At their defaults the simulator is the paper's, and they are left out of :meth:`Scenario.to_dict`
(and so of every digest, log and file), so that every existing result stays as it was.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

from uavloc.errors import ScenarioError
from uavloc.files import read_toml
from uavloc.validation import Rule, check_mapping, label, setting, short_repr, validate

Point = tuple[float, float]
CoverageMode = Literal["per_interval", "joint"]
COVERAGE_MODES: tuple[str, ...] = typing.get_args(CoverageMode)

#: Keys a scenario file may use for a field: the paper's symbol -> the field (did-you-mean hints).
_SYMBOL_TO_FIELD = {
    "h": "altitude_m",
    "P": "transmit_power_w",
    "beta": "power_gain_db",
    "sigma2": "noise_power_dbm",
    "a": "waveform_constant",
    "V_max": "max_speed_mps",
    "vmax": "max_speed_mps",
    "N": "num_waypoints",
    "M": "samples_per_waypoint",
    "alpha": "confidence",
    "Delta_f": "flight_time_s",
    "target": "target_m",
    "takeoff": "takeoff_m",
}


#: Limits of the scenario fields (``docs/limits.md``). They keep one mission's work and memory
#: bounded and every derived number finite: a mission's cost grows with ``N`` (about a minute
#: for the slowest planner at ``N = 200``), the range samples with ``M``, and the ML estimate's
#: grid with the area times the number of annuli.
MAX_WAYPOINTS = 200
MAX_INITIAL_WAYPOINTS = 20
MAX_SAMPLES = 100_000
MAX_AREA_SIDE_M = 5_000.0
#: Upper limits of the positive physical quantities, in their own units.
MAX_VALUE: dict[str, float] = {
    "altitude_m": 10_000.0,
    "max_speed_mps": 1_000.0,
    "flight_time_s": 3_600.0,
    "transmit_power_w": 1e6,
    "waveform_constant": 1e6,
}
#: Smallest positive value of those quantities: below it the noise model divides by ~0.
MIN_POSITIVE = 1e-9
#: Largest magnitude of the decibel fields: 10^(x/10) stays a normal float.
MAX_ABS_DB = 300.0
#: Largest range noise std at the far corner of the area, metres: beyond it an interval is
#: meaningless and its squared radii lose every digit of the region's size.
MAX_NOISE_STD_M = 1e5
#: Largest mean NLoS bias, metres (a bias beyond the area's size is not a range measurement).
MAX_NLOS_BIAS_M = 10_000.0
#: The error-model fields and their defaults (the paper's model): omitted from ``to_dict`` there.
ERROR_MODEL_DEFAULTS: dict[str, float] = {
    "nlos_probability": 0.0,
    "nlos_bias_mean_m": 20.0,
    "noise_dof": math.inf,
}


def _positive(default: float, name: str, unit: str, symbol: str) -> Any:
    """A positive physical quantity with its supported range ``[MIN_POSITIVE, MAX_VALUE[name]]``."""
    return setting(default, gt=0, limit=(MIN_POSITIVE, MAX_VALUE[name]), unit=unit, symbol=symbol)


def _decibels(default: float, unit: str, symbol: str) -> Any:
    return setting(default, limit=(-MAX_ABS_DB, MAX_ABS_DB), unit=unit, symbol=symbol)


@dataclass(frozen=True)
class Scenario:
    """Parameters of one localization mission (the paper's Table I and Sec. V).

    Attributes
    ----------
    altitude_m : float
        Flight altitude ``h`` of the UAV above the ground plane, metres. Must be > 0.
    transmit_power_w : float
        Transmit power ``P`` of the sensing signal, watts. Must be > 0.
    power_gain_db : float
        Power-gain factor ``beta`` (antenna gains, radar cross-section, wavelength), dB.
    noise_power_dbm : float
        Received noise power ``sigma^2``, dBm.
    waveform_constant : float
        The constant ``a`` of (4), depending on the waveform and the delay estimator. Must be > 0.
    max_speed_mps : float
        Maximum flight speed ``V_max``, metres per second. Must be > 0.
    num_waypoints : int
        Number ``N`` of planned waypoints after the initial ones. Must be >= 0.
    samples_per_waypoint : int
        Number ``M`` of two-way ToA range samples taken while hovering at a waypoint. Must be >= 2
        (the sample variance (6) needs two).
    confidence : float
        Confidence level ``alpha`` of each range interval (7), in (0, 1]. ``alpha = 1`` gives
        unbounded intervals.
    flight_time_s : float
        Flight duration ``Delta_f`` between consecutive waypoints, seconds. Must be > 0.
    area_m : tuple of float
        Side lengths ``(L_x, L_y)`` of the rectangular area ``[0, L_x] x [0, L_y]``, metres.
    target_m : tuple of float
        Ground position ``p_s`` of the target, metres; must lie in the area. Only the simulator
        and the known-target planner (Baseline 1) may read it.
    takeoff_m : tuple of float
        Take-off point ``u_0``, metres; the last initial waypoint.
    initial_waypoints_m : tuple of tuple of float
        The ``N_init`` predefined waypoints flown before planning starts, in flight order; the
        last must be the take-off point ``u_0``, consecutive ones at most one step apart.
    coverage : {"per_interval", "joint"}
        How the per-interval confidence level is set: the paper's ``alpha`` for each interval,
        or ``alpha ** (1 / K)`` for each of the ``K`` intervals so the region covers with ``alpha``.
    nlos_probability : float
        Probability, in [0, 1], that a waypoint is non-line-of-sight (NLoS), independently of the
        others; the simulator only. 0 (the default) is the paper's line-of-sight model.
    nlos_bias_mean_m : float
        Mean of the positive bias an NLoS waypoint adds to all its samples, metres: exponentially
        distributed (O'Lone et al. 2019). Read only when ``nlos_probability > 0``.
    noise_dof : float
        Degrees of freedom ``nu > 2`` of Student-t range noise, scaled to the paper's variance
        ``(eta d^2)^2``; ``inf`` (the default) is the paper's Gaussian noise.
    """

    altitude_m: float = _positive(100.0, "altitude_m", "m", "h")
    transmit_power_w: float = _positive(0.5, "transmit_power_w", "W", "P")
    power_gain_db: float = _decibels(-50.0, "dB", "beta")
    noise_power_dbm: float = _decibels(-110.0, "dBm", "sigma^2")
    waveform_constant: float = _positive(1.0, "waveform_constant", "", "a")
    max_speed_mps: float = _positive(30.0, "max_speed_mps", "m/s", "V_max")
    num_waypoints: int = setting(15, ge=0, limit=MAX_WAYPOINTS, unit="waypoints", symbol="N")
    samples_per_waypoint: int = setting(
        41,
        ge=2,
        limit=MAX_SAMPLES,
        unit="samples per waypoint",
        why="the sample variance needs two samples",
        symbol="M",
    )
    confidence: float = setting(0.99, gt=0, le=1, symbol="alpha")
    flight_time_s: float = _positive(4.0, "flight_time_s", "s", "Delta_f")
    area_m: Point = setting(
        (1000.0, 1000.0), each=Rule(gt=0, limit=MAX_AREA_SIDE_M, unit="m"), symbol="(L_x, L_y)"
    )
    target_m: Point = setting((900.0, 600.0), symbol="p_s")
    takeoff_m: Point = setting((0.0, 50.0), symbol="u_0")
    initial_waypoints_m: tuple[Point, ...] = setting(
        ((100.0, 0.0), (100.0, 100.0), (0.0, 50.0)),
        min_len=1,
        max_len=MAX_INITIAL_WAYPOINTS,
        items="waypoint",
        why="the last is the take-off point",
    )
    coverage: CoverageMode = "per_interval"
    nlos_probability: float = setting(0.0, ge=0, le=1, symbol="p_NLoS")
    nlos_bias_mean_m: float = setting(
        20.0, gt=0, limit=MAX_NLOS_BIAS_M, unit="m", why="an exponential bias needs a positive mean"
    )
    noise_dof: float = setting(
        math.inf, gt=2, finite=False, symbol="nu", why="Student-t noise has a finite variance only above 2"
    )

    def __post_init__(self) -> None:
        validate(self, ScenarioError)
        # What involves several fields: the points in the area, the initial legs, the noise.
        for name in ("target_m", "takeoff_m"):
            self._check_in_area(label(Scenario, name), getattr(self, name))
        initial = self.initial_waypoints_m
        for i, point in enumerate(initial):
            self._check_in_area(f"initial_waypoints_m[{i}]", point)
        if math.dist(initial[-1], self.takeoff_m) > 1e-9:
            raise ScenarioError(
                f"initial_waypoints_m ends at {list(initial[-1])} but must end at the take-off point "
                f"takeoff_m = {list(self.takeoff_m)}"
            )
        for i in range(1, len(initial)):
            leg = math.dist(initial[i - 1], initial[i])
            if leg > self.step_m + 1e-9:
                raise ScenarioError(
                    f"initial_waypoints_m[{i - 1}] -> [{i}] is {leg:.1f} m, longer than the step bound "
                    f"V_max * Delta_f = {self.step_m:g} m"
                )
        far = math.hypot(*self.area_m) ** 2 + self.altitude_m**2  # squared slant range to the far corner
        if not self.eta_per_m * far <= MAX_NOISE_STD_M:
            raise ScenarioError(
                f"the range noise eta d^2 at the far corner of the area is {self.eta_per_m * far:.3g} m, "
                "above "
                f"the limit of {MAX_NOISE_STD_M:g} m: raise transmit_power_w (P) or power_gain_db (beta), "
                "lower noise_power_dbm or waveform_constant, or shrink area_m (docs/limits.md)"
            )

    def _check_in_area(self, name: str, point: Point) -> None:
        lx, ly = self.area_m
        if not (0.0 <= point[0] <= lx and 0.0 <= point[1] <= ly):
            raise ScenarioError(f"{name} = {list(point)} is outside the area [0, {lx:g}] x [0, {ly:g}] m")

    # ----------------------------------------------------------------- construction
    @classmethod
    def paper(cls) -> Scenario:
        """Return the scenario of the paper's Sec. V and Table I."""
        return cls()

    def replace(self, **changes: Any) -> Scenario:
        """Return a copy with some fields changed (validated like a new scenario)."""
        check_mapping(Scenario, changes, "", ScenarioError, "scenario key", _SYMBOL_TO_FIELD)
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """Build a scenario from a mapping of field names (missing fields take Table I values)."""
        if not isinstance(data, Mapping):
            raise ScenarioError(f"a scenario must be a table of parameters, got {type(data).__name__}")
        check_mapping(cls, data, "", ScenarioError, "scenario key", _SYMBOL_TO_FIELD)
        return cls(**dict(data))

    def to_dict(self) -> dict[str, Any]:
        """Return the fields as plain TOML/JSON-friendly values (lists for points).

        The error-model fields appear only where they differ from the paper's model.
        """
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ERROR_MODEL_DEFAULTS and value == ERROR_MODEL_DEFAULTS[f.name]:
                continue  # the paper's model: digests, logs and files stay as they were
            if f.name == "initial_waypoints_m":
                value = [list(p) for p in value]
            elif isinstance(value, tuple):
                value = list(value)
            out[f.name] = value
        return out

    @classmethod
    def load_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario from a TOML file: top-level keys or a ``[scenario]`` table."""
        path = Path(path)
        data = read_toml(path, "scenario file", ScenarioError)
        if "scenario" in data and isinstance(data["scenario"], dict):
            # A run configuration: the scenario is its [scenario] table; other tables are not ours.
            stray = sorted(set(data) - {"scenario", "mission", "planners", "sweep"})
            if stray:
                raise ScenarioError(
                    f"{path}: {short_repr(stray[0])} is outside the [scenario] table and not a known table"
                )
            data = data["scenario"]
        try:
            return cls.from_dict(data)
        except ScenarioError as exc:
            raise ScenarioError(f"{path}: {exc}") from None

    def save_toml(self, path: str | Path) -> None:
        """Write the scenario as a TOML file with one key per field."""
        import tomli_w

        Path(path).write_text(tomli_w.dumps(self.to_dict()), encoding="utf-8")

    def digest(self) -> str:
        """Return a short stable hash of the parameters (identifies the scenario in studies)."""
        canonical = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canonical.encode()).hexdigest()[:16]

    # ----------------------------------------------------------------- derived values
    @property
    def noise_power_w(self) -> float:
        """Receiver noise power ``sigma^2`` in watts (``-110 dBm = 1e-14 W``)."""
        return 10.0 ** ((self.noise_power_dbm - 30.0) / 10.0)

    @property
    def power_gain(self) -> float:
        """Power-gain factor ``beta`` as a linear ratio (``-50 dB = 1e-5``)."""
        return 10.0 ** (self.power_gain_db / 10.0)

    @property
    def eta_per_m(self) -> float:
        """``eta = sqrt(a sigma^2 / (beta P))`` in 1/m: the range noise std is ``eta d^2`` (4)."""
        return math.sqrt(
            self.waveform_constant * self.noise_power_w / (self.power_gain * self.transmit_power_w)
        )

    @property
    def step_m(self) -> float:
        """Largest distance between consecutive waypoints, ``V_max * Delta_f``, metres."""
        return self.max_speed_mps * self.flight_time_s

    @property
    def num_initial(self) -> int:
        """Number ``N_init`` of predefined initial waypoints."""
        return len(self.initial_waypoints_m)

    @property
    def num_annuli(self) -> int:
        """Number ``K = N_init + N`` of range intervals a full mission collects."""
        return self.num_initial + self.num_waypoints

    @property
    def interval_level(self) -> float:
        """Confidence level of each range interval: ``alpha`` or, in joint mode, ``alpha ** (1/K)``."""
        if self.coverage == "joint":
            return self.confidence ** (1.0 / self.num_annuli)
        return self.confidence

    @cached_property
    def t_quantile(self) -> float:
        """Two-sided critical t value of (8): quantile ``(1 + level) / 2`` with ``M - 1`` dof."""
        return t_critical(self.interval_level, self.samples_per_waypoint)

    @property
    def line_of_sight(self) -> bool:
        """True for the paper's error model: no NLoS waypoint and Gaussian noise."""
        return self.nlos_probability == 0.0 and math.isinf(self.noise_dof)

    @property
    def expected_coverage(self) -> float:
        """Probability that the full region ``S_N`` contains the target, ``level ** K``."""
        return self.interval_level**self.num_annuli


def t_critical(level: float, num_samples: int) -> float:
    """Return the two-sided critical t value for a ``level`` interval from ``num_samples`` samples.

    Parameters
    ----------
    level : float
        Confidence level in (0, 1]; 1 gives ``inf``.
    num_samples : int
        Number of samples ``M >= 2``; the t distribution has ``M - 1`` degrees of freedom.
    """
    if not 0.0 < level <= 1.0:
        raise ScenarioError(f"confidence level {level!r} is outside the allowed range (0, 1]")
    if num_samples < 2:
        raise ScenarioError(f"{num_samples} range samples given; at least 2 are needed for a t interval")
    if level == 1.0:
        return math.inf
    return _t_ppf(float(level), int(num_samples))


@functools.lru_cache(maxsize=4096)
def _t_ppf(level: float, num_samples: int) -> float:
    # Cached: a session computes one interval per measurement, mostly of the same sample count.
    # stdtrit is the t distribution's inverse CDF (what scipy.stats.t.ppf calls), without
    # importing scipy.stats, which is much slower to import; scipy.special itself is imported here,
    # on the first interval, so that commands given radii (not samples) never load it.
    from scipy import special

    return float(special.stdtrit(num_samples - 1, 0.5 * (1.0 + level)))
