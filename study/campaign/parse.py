"""Campaign files (TOML, read with :mod:`tomllib`) and their validation.

Every problem is reported as a :class:`CampaignError` naming the file, the key and what is allowed; the
command line turns it into one message and exit status 2 before anything is written.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import re
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from model import ParameterError, Vehicle
from model.manoeuvres import MANOEUVRES, manoeuvre_from_dict
from model.paper import CONFIGURATIONS, ORIGINAL_READINGS
from model.road import COHERENCE_MODELS, ISO8608_CLASSES
from model.suspension import ARB_CONVENTIONS

from ..common.errors import CampaignError
from .design import VARIABLES, BaseConfig, output_units
from .scenarios import AGGREGATES, OVERRIDES, Scenario, aggregate_column, exposure_allowed, with_speed
from .sensitivity import METHODS, SensitivitySpec
from .uncertainty import DISTRIBUTIONS, SPECIAL, Uncertain, vehicle_units

__all__ = ["Bound", "Campaign", "CampaignError", "Constraint", "DesignVariable", "load_campaign", "parse_campaign"]

KINDS = ("optimisation", "grid", "sensitivity")  # an optimisation by the [algorithm] name'd pymoo algorithm
LEGACY_KINDS = {"nsga2": "optimisation"}  # the name runs written before it was renamed keep in campaign.toml
ALGORITHMS = ("nsga2", "nsga3", "moead", "smsemoa", "agemoea")
TERMINATIONS = ("generations", "ftol", "hvtol")
SENSES = ("min", "max")
BACKENDS = ("loky", "dask")
NAME_PATTERN = r"[A-Za-z0-9][A-Za-z0-9._-]*"  # a campaign name is one path component: no separators, no ".."
REFERENCES = CONFIGURATIONS


@dataclass(frozen=True)
class DesignVariable:
    """A design variable with its bounds; ``points`` (grid studies) and ``scale`` ("linear" or "log")."""

    name: str
    low: float
    high: float
    scale: str = "linear"
    points: int | None = None

    @property
    def unit(self) -> str:
        return VARIABLES[self.name].unit


@dataclass(frozen=True)
class Bound:
    """A constraint bound: an absolute ``value`` or ``factor`` times a reference configuration's value."""

    value: float | None = None
    relative_to: str | None = None
    factor: float = 1.0

    def resolve(self, index: str, references: dict[str, dict[str, float]]) -> float:
        """The bound's value for ``index`` given the reference configurations' outputs."""
        if self.relative_to is None:
            return float(self.value)  # type: ignore[arg-type]
        return self.factor * references[self.relative_to][index]


@dataclass(frozen=True)
class Constraint:
    """``lower <= index <= upper`` (either may be absent)."""

    index: str
    upper: Bound | None = None
    lower: Bound | None = None


@dataclass(frozen=True)
class Campaign:
    """A validated campaign (module docstring of :mod:`study.campaign.parse`; every key in
    docs/campaign-reference.md)."""

    name: str
    path: Path
    source: str
    kind: str
    base: BaseConfig
    variables: tuple[DesignVariable, ...]
    objectives: tuple[str, ...]
    constraints: tuple[Constraint, ...]
    population: int = 40
    generations: int = 20
    seed: int = 1
    senses: tuple[str, ...] = ()
    algorithm: str = "nsga2"
    termination: str = "generations"
    ftol: float = 0.0025
    hvtol: float = 0.001
    period: int = 30
    n_jobs: int | str = "auto"
    backend: str = "loky"
    scheduler: str = "local"
    chunks_per_worker: int | None = None
    chunk_timeout: float | None = None
    output: Path = field(default_factory=lambda: Path("reports/runs"))
    cache: Path | None = field(default_factory=lambda: Path("reports/cache"))
    sensitivity: SensitivitySpec | None = None  # kind "sensitivity": the [sensitivity] table
    uncertain: tuple[Uncertain, ...] = ()  # [[uncertain]]: operating parameters the selected designs meet
    robustness_samples: int = 200  # [robustness] samples: the size of their sample
    robustness_seed: int = 1  # [robustness] seed

    @property
    def variable_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variables)

    @property
    def source_sha256(self) -> str:
        """SHA-256 of the campaign file's text."""
        return hashlib.sha256(self.source.encode()).hexdigest()

    @property
    def objective_senses(self) -> tuple[str, ...]:
        """``"min"`` or ``"max"`` for each objective (``senses`` if given, else every objective minimised)."""
        return self.senses or ("min",) * len(self.objectives)

    @property
    def signs(self) -> tuple[float, ...]:
        """+1 for each minimised objective, -1 for each maximised one (pymoo minimises ``sign * value``)."""
        return tuple(-1.0 if s == "max" else 1.0 for s in self.objective_senses)

    def references_needed(self) -> set[str]:
        """Paper configurations to evaluate under the base: the ACS, and any a bound refers to."""
        names = {"acs"}
        for c in self.constraints:
            for b in (c.upper, c.lower):
                if b is not None and b.relative_to:
                    names.add(b.relative_to)
        return names


class _Reader:
    """Typed access to a TOML table with file/key-qualified errors."""

    def __init__(self, path: Path, table: dict[str, Any], where: str) -> None:
        self.path, self.table, self.where = path, table, where
        self.used: set[str] = set()

    def fail(self, key: str, message: str) -> CampaignError:
        location = f"{self.where}.{key}" if self.where else key
        return CampaignError(f"{self.path}: [{location}] {message}")

    def get(
        self,
        key: str,
        kinds: type | tuple[type, ...],
        default: Any = ...,
        *,
        allowed: tuple | None = None,
        within: tuple[int, int] | None = None,
    ) -> Any:
        """The value at ``key``, checked for type, finiteness, ``allowed`` values and the closed interval
        ``within`` (integers); ``default`` when absent (required when omitted)."""
        self.used.add(key)
        if key not in self.table:
            if default is ...:
                raise self.fail(key, "is required")
            return default
        value = self.table[key]
        kinds_t = kinds if isinstance(kinds, tuple) else (kinds,)
        if float in kinds_t and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if (isinstance(value, bool) and bool not in kinds_t) or not isinstance(value, kinds_t):
            names = " or ".join(k.__name__ for k in kinds_t)
            raise self.fail(key, f"must be {names}; got {value!r} ({type(value).__name__})")
        if isinstance(value, float) and not math.isfinite(value):
            raise self.fail(key, f"must be finite; got {value!r}")
        if allowed is not None and value not in allowed:
            raise self.fail(key, f"= {value!r} is not allowed; expected one of {', '.join(map(repr, allowed))}")
        if within is not None and not within[0] <= value <= within[1]:
            raise self.fail(key, f"= {value} is not allowed; expected an integer in [{within[0]}, {within[1]}]")
        return value

    def table_at(self, key: str, default: Any = ...) -> _Reader:
        value = self.get(key, dict, {} if default is ... else default)
        return _Reader(self.path, value, f"{self.where}.{key}" if self.where else key)

    def done(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            allowed = ", ".join(sorted(self.used))
            raise self.fail(unknown[0], f"is not a known key; allowed here: {allowed}")


def _one_road(r: _Reader) -> None:
    if "road_class" in r.table and "roughness" in r.table:
        raise r.fail("roughness", "and road_class are both given; give one (road_class sets the ISO 8608 roughness)")


def _base(r: _Reader) -> BaseConfig:
    _one_road(r)
    defaults = BaseConfig()
    base = BaseConfig(
        suspension=r.get("suspension", str, defaults.suspension, allowed=("acs", "apr_ihps")),
        start=r.get("start", str, defaults.start, allowed=CONFIGURATIONS),
        arb_convention=r.get("arb_convention", str, defaults.arb_convention, allowed=ARB_CONVENTIONS),
        original_reading=r.get("original_reading", str, defaults.original_reading, allowed=tuple(ORIGINAL_READINGS)),
        road_class=r.get("road_class", str, defaults.road_class, allowed=tuple(ISO8608_CLASSES)),
        roughness=r.get("roughness", float, None),
        speed_kmh=r.get("speed_kmh", float, defaults.speed_kmh),
        waviness=r.get("waviness", float, defaults.waviness),
        coherence=r.get("coherence", str, defaults.coherence, allowed=COHERENCE_MODELS),
        comfort=r.get("comfort", dict, {"kind": "cg"}),
        grid=r.get("grid", dict, {}),
        lateral_acceleration=r.get("lateral_acceleration", float, defaults.lateral_acceleration),
        limit_roll_angle=r.get("limit_roll_angle", float, defaults.limit_roll_angle),
        gas_temperature=r.get("gas_temperature", float, defaults.gas_temperature),
        vehicle=r.get("vehicle", dict, {}),
    )
    r.done()
    if base.suspension == "apr_ihps" and base.start == "acs":
        raise r.fail(
            "start",
            "= 'acs' has no PR-IHPS; an 'apr_ihps' study starts from 'apr_ihps_original' or 'apr_ihps_optimized'",
        )
    if base.suspension == "acs" and base.start != "acs":
        raise r.fail("start", f"= {base.start!r} is not an ACS; an 'acs' study starts from 'acs'")
    return _checked(r, base)


GAS_TEMPERATURES = (213.15, 373.15)  # K: the accumulators' gas temperatures a campaign may state

# RoadInput's fields and the campaign keys that set them
_ROAD_KEYS = {"speed": "speed_kmh", "roughness": "roughness", "waviness": "waviness", "coherence": "coherence"}


def _checked(r: _Reader, base: BaseConfig) -> BaseConfig:
    """``base`` after checking that its road, comfort point, grid and vehicle build and its handling values
    are in range (``r`` names the table: ``[base]`` or a scenario)."""
    known = {f.name for f in fields(Vehicle)}
    unknown = sorted(set(base.vehicle) - known)
    if unknown:
        raise r.fail("vehicle", f"has no parameter {unknown[0]!r}; allowed: {', '.join(sorted(known))}")
    for key, build in (
        ("speed_kmh", base.road),
        ("comfort", base.comfort_point),
        ("grid", base.frequency_grid),
        ("vehicle", base.vehicle_parameters),
    ):
        try:
            build()
        except (ParameterError, TypeError) as error:
            if key == "speed_kmh":  # the road: name the key of the field to blame
                key = _ROAD_KEYS.get(
                    getattr(error, "field", None), "road_class" if base.roughness is None else "roughness"
                )
            raise r.fail(key, str(error)) from None
    if not 0.0 < base.limit_roll_angle < 0.5:
        raise r.fail(
            "limit_roll_angle", f"= {base.limit_roll_angle!r} rad is not allowed; expected a value in (0, 0.5)"
        )
    if not GAS_TEMPERATURES[0] <= base.gas_temperature <= GAS_TEMPERATURES[1]:
        raise r.fail(
            "gas_temperature",
            f"= {base.gas_temperature!r} K is not allowed; expected an absolute temperature in "
            f"[{GAS_TEMPERATURES[0]:g}, {GAS_TEMPERATURES[1]:g}] K (-60 C to +100 C)",
        )
    if not 0.0 < base.lateral_acceleration <= 20.0:
        # positive: the handling checks compare roll angles and moments with the ACS's by their signed values
        raise r.fail(
            "lateral_acceleration", f"= {base.lateral_acceleration!r} m/s^2 is not allowed; expected a value in (0, 20]"
        )
    return base


def _variables(r: _Reader, base: BaseConfig, kind: str) -> tuple[DesignVariable, ...]:
    if not r.table:
        raise CampaignError(
            f"{r.path}: [variables] needs at least one design variable; allowed: {', '.join(VARIABLES)}"
        )
    out = []
    for name in r.table:
        if name not in VARIABLES:
            raise r.fail(name, f"is not a design variable; allowed: {', '.join(VARIABLES)}")
        spec = VARIABLES[name]
        if base.suspension not in spec.suspensions:
            raise r.fail(name, f"does not apply to suspension {base.suspension!r} (only {', '.join(spec.suspensions)})")
        v = r.table_at(name)
        low = v.get("low", float)
        high = v.get("high", float)
        scale = v.get("scale", str, "linear", allowed=("linear", "log"))
        points = v.get("points", int, None, within=(2, 1000))
        v.done()
        if not low < high:
            raise v.fail("low", f"= {low:g} must be below high = {high:g} {spec.unit}")
        if low < spec.low or high > spec.high:
            raise v.fail(
                "low" if low < spec.low else "high",
                f"bounds [{low:g}, {high:g}] {spec.unit} leave the physical range "
                f"[{spec.low:g}, {spec.high:g}] {spec.unit}",
            )
        if scale == "log" and low <= 0:
            raise v.fail("scale", "= 'log' needs a positive low bound")
        if kind == "grid" and (points is None or points < 2):
            raise v.fail("points", "is required for a grid study: an integer of at least 2")
        out.append(DesignVariable(name, low, high, scale, points))
    r.used.update(r.table)
    if kind == "grid" and len(out) > 2:
        raise CampaignError(f"{r.path}: [variables] a grid study sweeps one or two variables; got {len(out)}")
    names = {v.name for v in out}
    if "C_a" in names and "V_p" in names:
        raise CampaignError(f"{r.path}: [variables] C_a and V_p cannot both be design variables (C_a sets V_p)")
    return tuple(out)


def _fixed(r: _Reader, base: BaseConfig, variables: tuple[DesignVariable, ...]) -> dict[str, float]:
    out = {}
    designed = {v.name for v in variables}
    for name in list(r.table):
        if name not in VARIABLES:
            raise r.fail(name, f"is not a design variable; allowed: {', '.join(VARIABLES)}")
        spec = VARIABLES[name]
        if base.suspension not in spec.suspensions:
            raise r.fail(name, f"does not apply to suspension {base.suspension!r} (only {', '.join(spec.suspensions)})")
        if name in designed:
            raise r.fail(name, "is also a design variable; fix it or vary it, not both")
        value = r.get(name, float)
        if not spec.low <= value <= spec.high:
            raise r.fail(
                name, f"= {value:g} {spec.unit} leaves the physical range [{spec.low:g}, {spec.high:g}] {spec.unit}"
            )
        out[name] = value
    r.done()
    if ("C_a" in out and ("V_p" in out or "V_p" in designed)) or ("C_a" in designed and "V_p" in out):
        raise CampaignError(f"{r.path}: [fixed] C_a and V_p cannot both be set (C_a sets V_p)")
    return out


def _new_name(r: _Reader, names: set[str], twice: str = "") -> str:
    """The table's ``name``: lower-case letters, digits and ``_``, not among ``names`` (to which it is added)."""
    name = r.get("name", str)
    if not re.fullmatch(r"[a-z][a-z0-9_]*", name):
        raise r.fail(
            "name", f"= {name!r} is not allowed; expected lower-case letters, digits and _, starting with a letter"
        )
    if name in names:
        raise r.fail("name", f"= {name!r} is used twice{twice}")
    names.add(name)
    return name


def _manoeuvres(path: Path, items: list, base: BaseConfig) -> tuple[dict[str, Any], ...]:
    out = []
    names = set()
    for i, item in enumerate(items):
        where = f"manoeuvres.{i + 1}"
        if not isinstance(item, dict):
            raise CampaignError(
                f"{path}: [{where}] must be a table with keys name, kind and the manoeuvre's parameters"
            )
        r = _Reader(path, item, where)
        _new_name(r, names)
        kind = r.get("kind", str, allowed=tuple(MANOEUVRES))
        r.get("solver", str, "linear", allowed=("linear", "nonlinear"))
        spec = dict(item)
        params = {k: v for k, v in with_speed(spec, base.speed_kmh).items() if k not in ("name", "solver")}
        try:
            manoeuvre_from_dict(params).inputs(base.vehicle_parameters().wheelbase)
        except (ParameterError, TypeError) as error:
            at = f" (crossed at [base] speed_kmh = {base.speed_kmh:g} km/h)" if "speed_kmh" not in spec else ""
            raise CampaignError(f"{path}: [{where}] ({kind}){at} {error}") from None
        out.append(spec)
    return tuple(out)


def _scenarios(path: Path, items: list, base: BaseConfig) -> tuple[Scenario, ...]:
    """The ``[[scenarios]]`` entries: name, ``share`` of the mission time and overrides of ``[base]``."""
    if not items:
        return ()
    out, names = [], set()
    kinds = {"road_class": str, "coherence": str, "comfort": dict, "vehicle": dict}
    allowed = {"road_class": tuple(ISO8608_CLASSES), "coherence": COHERENCE_MODELS}
    for i, item in enumerate(items):
        where = f"scenarios.{i + 1}"
        if not isinstance(item, dict):
            raise CampaignError(f"{path}: [{where}] must be a table with keys name, share and [base] overrides")
        r = _Reader(path, item, where)
        _one_road(r)
        name = _new_name(r, names, "; scenario names must differ")
        share = r.get("share", float)
        if share < 0:
            raise r.fail("share", f"= {share!r} is not allowed; expected a time share >= 0")
        overrides = {
            key: r.get(key, kinds.get(key, float), allowed=allowed.get(key)) for key in OVERRIDES if key in item
        }
        r.used.update(OVERRIDES)
        r.done()
        scenario = Scenario(name, share, overrides)
        applied = _checked(r, scenario.apply(base))
        _manoeuvres_at_speed(r, applied)
        out.append(scenario)
    total = sum(s.share for s in out)
    if not total > 0:
        raise CampaignError(
            f"{path}: [scenarios.share] the time shares sum to {total:g}; expected a positive total (each >= 0)"
        )
    return tuple(out)


def _manoeuvres_at_speed(r: _Reader, base: BaseConfig) -> None:
    """Check that a scenario's manoeuvres build and fit their window at its speed and on its vehicle (a bump
    without a speed of its own is crossed at the scenario's, :func:`study.campaign.scenarios.with_speed`)."""
    if "speed_kmh" not in r.table and "vehicle" not in r.table:
        return
    wheelbase = base.vehicle_parameters().wheelbase
    for spec in base.manoeuvres:
        params = {k: v for k, v in with_speed(spec, base.speed_kmh).items() if k not in ("name", "solver")}
        try:
            manoeuvre_from_dict(params).inputs(wheelbase)
        except (ParameterError, TypeError) as error:
            key = "speed_kmh" if "speed_kmh" in r.table else "vehicle"
            raise r.fail(
                key,
                f"= {r.table[key]!r}: manoeuvre {spec['name']!r} ({spec['kind']}) at {base.speed_kmh:g} km/h: {error}",
            ) from None


class _Outputs:
    """What an objective or a constraint may name: every output of the base and of each scenario
    (``<scenario>.<output>``), and aggregates over the scenarios (``over = "scenarios"``, ``aggregate``)."""

    def __init__(self, base: BaseConfig, scenarios: tuple[Scenario, ...]) -> None:
        self.scenarios = scenarios
        self.base = output_units(base.comfort_point(), base.manoeuvre_objects())
        self.per_scenario = {}
        for s in scenarios:
            applied = s.apply(base)
            self.per_scenario[s.name] = output_units(applied.comfort_point(), applied.manoeuvre_objects())
        self.names = dict(self.base)
        for s, units in self.per_scenario.items():
            self.names |= {f"{s}.{k}": u for k, u in units.items()}
        self.aggregates: list[tuple[str, str, tuple[str, ...]]] = []

    def columns(self, r: _Reader, worst: tuple[str, ...], allow_all: bool) -> list[str]:
        """The columns an entry names, one per worst-case side in ``worst`` ("max" for a minimised objective or
        an upper bound, "min" for a maximised one or a lower bound); registers the aggregates it needs."""
        index = r.get("index", str)
        over = r.get("over", str, None, allowed=("scenarios",))
        aggregate = r.get("aggregate", str, None, allowed=AGGREGATES if allow_all else AGGREGATES[:-1])
        if over is None and aggregate is None:
            if "scenarios" in r.table:
                raise r.fail("scenarios", "selects the scenarios of an aggregate: it needs over and aggregate")
            if index not in self.names:
                prefix, _, rest = index.partition(".")
                if rest and prefix in self.per_scenario:
                    raise r.fail(
                        "index",
                        f"= {index!r}: scenario {prefix!r} has no output {rest!r}; "
                        f"its outputs: {', '.join(self.per_scenario[prefix])}",
                    )
                if rest and self.scenarios:
                    raise r.fail(
                        "index",
                        f"= {index!r} names an unknown scenario {prefix!r}; scenarios: "
                        f"{', '.join(s.name for s in self.scenarios)}",
                    )
                raise r.fail("index", f"= {index!r} is not allowed; expected one of {', '.join(map(repr, self.names))}")
            return [index]
        if over is None or aggregate is None:
            missing = "over" if over is None else "aggregate"
            raise r.fail(missing, "is required with " + ("aggregate" if over is None else "over = 'scenarios'"))
        if not self.scenarios:
            raise r.fail("over", "= 'scenarios' needs [[scenarios]] entries; the campaign has none")
        subset = self._subset(r, aggregate)
        for s, units in self.per_scenario.items():
            if subset and s not in subset:
                continue
            if index not in units:
                raise r.fail(
                    "index",
                    f"= {index!r}: scenario {s!r} cannot produce it (aggregate over scenarios); "
                    f"its outputs: {', '.join(units)}",
                )
        if aggregate == "exposure" and not exposure_allowed(index):
            raise r.fail(
                "aggregate",
                f"= 'exposure' (ISO 2631-1 combined exposure) applies to the frequency-weighted RMS accelerations "
                f"R_I and a_w_<channel> (energy-equivalent RMS) and to a manoeuvre's vibration dose values "
                f"<manoeuvre>.<channel>_vdv (fourth-power sum) only; got index = {index!r}; use 'mean' or 'max'",
            )
        if aggregate == "all":
            return [f"{s.name}.{index}" for s in self.scenarios if not subset or s.name in subset]
        kinds = [aggregate] if aggregate in ("exposure", "mean") else list(worst)
        for kind in kinds:
            if (kind, index, subset) not in self.aggregates:
                self.aggregates.append((kind, index, subset))
        return [aggregate_column(kind, index, subset) for kind in kinds]

    def _subset(self, r: _Reader, aggregate: str) -> tuple[str, ...]:
        """The entry's ``scenarios = [...]`` (in the campaign's order; () when absent or naming them all)."""
        names = [s.name for s in self.scenarios]
        chosen = r.get("scenarios", list, None)
        if chosen is None:
            return ()
        if not chosen or not all(isinstance(n, str) for n in chosen) or len(set(chosen)) != len(chosen):
            raise r.fail("scenarios", f"must list distinct scenario names; got {chosen!r}")
        unknown = [n for n in chosen if n not in names]
        if unknown:
            raise r.fail("scenarios", f"names an unknown scenario {unknown[0]!r}; scenarios: {', '.join(names)}")
        shares = sum(s.share for s in self.scenarios if s.name in chosen)
        if aggregate in ("exposure", "mean") and not shares > 0:
            raise r.fail("scenarios", f"the time shares of {', '.join(chosen)} sum to 0; expected a positive total")
        return () if len(chosen) == len(names) else tuple(n for n in names if n in chosen)


def _bound(r: _Reader, key: str) -> Bound | None:
    if key not in r.table:
        r.used.add(key)
        return None
    value = r.get(key, (float, str, dict))
    if isinstance(value, float):
        return Bound(value=value)
    if isinstance(value, str):
        if value not in REFERENCES:
            raise r.fail(
                key, f"= {value!r} is not allowed; expected a number or one of {', '.join(map(repr, REFERENCES))}"
            )
        return Bound(relative_to=value)
    b = r.table_at(key)
    ref = b.get("relative_to", str, allowed=REFERENCES)
    factor = b.get("factor", float, 1.0)
    b.done()
    if not factor > 0:
        raise b.fail("factor", f"= {factor!r} is not allowed; expected a positive number")
    return Bound(relative_to=ref, factor=factor)


def _sensitivity(
    r: _Reader, kind: str, objectives: list[str], constraints: list[Constraint], named: _Outputs
) -> SensitivitySpec | None:
    """The ``[sensitivity]`` table of a ``kind = "sensitivity"`` campaign (:mod:`study.campaign.sensitivity`)."""
    if kind != "sensitivity":
        if r.table:
            raise r.fail(next(iter(r.table)), f"belongs to kind = 'sensitivity' studies; this campaign is {kind!r}")
        return None
    method = r.get("method", str, "sobol", allowed=METHODS)
    samples = r.get("samples", int, 1024, within=(2, 2**20))
    seed = r.get("seed", int, 1, within=(0, 2**32 - 1))
    second = r.get("second_order", bool, True)
    confidence = r.get("confidence", float, 0.95)
    resamples = r.get("resamples", int, 500, within=(10, 100000))
    levels = r.get("levels", int, 4, within=(2, 64))
    threshold = r.get("threshold", float, 0.05)
    default = list(dict.fromkeys([*objectives, *(c.index for c in constraints)]))
    indexes = r.get("indexes", list, default)
    r.done()
    if method == "sobol" and samples & (samples - 1):
        raise r.fail(
            "samples",
            f"= {samples} is not allowed for method = 'sobol'; expected a power of 2 (a Sobol' sequence is balanced "
            f"only at powers of 2), e.g. {1 << (samples.bit_length() - 1)} or {1 << samples.bit_length()}",
        )
    if method == "morris" and levels % 2:
        raise r.fail("levels", f"= {levels} is not allowed; expected an even number of grid levels (Morris)")
    if not 0.5 < confidence < 1.0:
        raise r.fail("confidence", f"= {confidence!r} is not allowed; expected a level in (0.5, 1)")
    if not 0.0 < threshold < 1.0:
        raise r.fail("threshold", f"= {threshold!r} is not allowed; expected a share in (0, 1)")
    if not indexes:
        raise r.fail(
            "indexes",
            f"lists no output (and the campaign has no objectives or constraints); allowed: {', '.join(named.names)}",
        )
    for index in indexes:
        if not isinstance(index, str) or index not in named.names:
            raise r.fail("indexes", f"= {index!r} is not allowed; expected outputs among {', '.join(named.names)}")
    if len(set(indexes)) != len(indexes):
        raise r.fail("indexes", "lists an output twice")
    return SensitivitySpec(method, samples, seed, second, confidence, resamples, levels, threshold, tuple(indexes))


def _uncertain(path: Path, items: list, kind: str, base: BaseConfig) -> tuple[Uncertain, ...]:
    """The ``[[uncertain]]`` entries (:mod:`study.campaign.uncertainty`)."""
    units = {**SPECIAL, **vehicle_units()}
    out: list[Uncertain] = []
    for i, item in enumerate(items):
        where = f"uncertain.{i + 1}"
        if not isinstance(item, dict):
            raise CampaignError(f"{path}: [{where}] must be a table with keys name, distribution, low, high")
        if kind != "optimisation":
            raise CampaignError(f"{path}: [{where}] applies to kind = 'optimisation' (its selected designs)")
        r = _Reader(path, item, where)
        name = r.get("name", str)
        if name not in units:
            raise r.fail("name", f"= {name!r} is not allowed; expected one of {', '.join(units)}")
        if any(u.name == name for u in out):
            raise r.fail("name", f"= {name!r} is declared twice")
        dist = r.get("distribution", str, "uniform", allowed=DISTRIBUTIONS)
        low, high = r.get("low", float), r.get("high", float)
        mean = r.get("mean", float) if dist != "uniform" else math.nan
        sd = r.get("sd", float) if dist != "uniform" else math.nan
        r.done()
        unit = units[name]
        if not low < high:
            raise r.fail("low", f"= {low:g} must be below high = {high:g} {unit}")
        if name == "gas_temperature" and low <= 0:
            raise r.fail("low", f"= {low:g} K is not allowed; expected an absolute temperature > 0 K")
        if name == "payload_mass" and low < 0:
            raise r.fail("low", f"= {low:g} kg is not allowed; expected a mass >= 0 kg")
        if dist != "uniform":
            if not sd > 0:
                raise r.fail("sd", f"= {sd:g} {unit} is not allowed; expected > 0")
            if not low <= mean <= high:
                raise r.fail(
                    "mean", f"= {mean:g} {unit} is not allowed; expected within [low, high] = [{low:g}, {high:g}]"
                )
            if dist == "normal" and min(mean - low, high - mean) < 4 * sd:
                raise r.fail(
                    "distribution",
                    f"= 'normal' needs low and high at least 4 sd from the mean (got {min(mean - low, high - mean):g}"
                    f" {unit} against 4 sd = {4 * sd:g} {unit}); use 'truncnormal' to truncate it",
                )
        out.append(Uncertain(name, dist, low, high, mean, sd, unit))
    if "payload_position" in {u.name for u in out} and "payload_mass" not in {u.name for u in out}:
        raise CampaignError(f"{path}: [uncertain] payload_position needs a payload_mass entry")
    vehicle = base.vehicle_parameters()
    for u in out:
        if u.name in vehicle_units():
            from model import ParameterError

            for value in (u.low, u.high):
                try:
                    vehicle.replace(**{u.name: value})
                except ParameterError as error:
                    raise CampaignError(f"{path}: [uncertain] {u.name}: {error}") from None
    return tuple(out)


def parse_campaign(text: str, path: str | os.PathLike[str] = "<campaign>") -> Campaign:
    """Validate a campaign from its TOML text.

    Raises
    ------
    CampaignError
        With the file, the key and what is allowed.
    """
    path = Path(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise CampaignError(f"{path}: not valid TOML: {error}") from None
    top = _Reader(path, data, "")
    meta = top.table_at("campaign")
    name = meta.get("name", str)
    if not re.fullmatch(NAME_PATTERN, name) or ".." in name:
        raise meta.fail(
            "name",
            f"= {name!r} is not allowed; expected letters, digits, '.', '_' and '-' (one path component, no '..')",
        )
    kind = LEGACY_KINDS.get(meta.table.get("kind"), meta.table.get("kind"))
    if kind != meta.table.get("kind"):
        meta.table = {**meta.table, "kind": kind}
    kind = meta.get("kind", str, allowed=KINDS)
    meta.get("description", str, "")
    meta.done()
    base = _base(top.table_at("base"))
    variables = _variables(top.table_at("variables"), base, kind)
    base = replace(
        base,
        fixed=_fixed(top.table_at("fixed"), base, variables),
        manoeuvres=_manoeuvres(path, top.get("manoeuvres", list, []), base),
    )
    scenarios = _scenarios(path, top.get("scenarios", list, []), base)
    named = _Outputs(base, scenarios)
    outputs = named.base
    objectives_raw = top.get("objectives", list, [])
    objectives, senses = [], []
    for i, item in enumerate(objectives_raw):
        if not isinstance(item, dict):
            raise CampaignError(f"{path}: [objectives] entry {i + 1} must be a table with key 'index'")
        o = _Reader(path, item, f"objectives.{i + 1}")
        sense = o.get("sense", str, "min", allowed=SENSES)
        (index,) = named.columns(o, ("max",) if sense == "min" else ("min",), allow_all=False)
        senses.append(sense)
        o.done()
        objectives.append(index)
    if kind == "optimisation" and not objectives:
        raise CampaignError(
            f"{path}: [objectives] an optimisation needs at least one objective; allowed indexes: {', '.join(outputs)}"
        )
    if len(set(objectives)) != len(objectives):
        raise CampaignError(f"{path}: [objectives] lists an index twice")
    constraints = []
    for i, item in enumerate(top.get("constraints", list, [])):
        if not isinstance(item, dict):
            raise CampaignError(f"{path}: [constraints] entry {i + 1} must be a table with keys index, upper, lower")
        c = _Reader(path, item, f"constraints.{i + 1}")
        upper, lower = _bound(c, "upper"), _bound(c, "lower")
        worst = (("max",) if upper else ()) + (("min",) if lower else ())
        columns = named.columns(c, worst or ("max",), allow_all=True)
        c.done()
        if upper is None and lower is None:
            raise c.fail("upper", "a constraint needs an upper or a lower bound")
        if upper and lower and upper.value is not None and lower.value is not None and lower.value > upper.value:
            raise c.fail("lower", f"= {lower.value:g} exceeds upper = {upper.value:g}")
        if len(columns) == 2 and columns[0].startswith("max("):  # worst case of both sides: max <= upper, min >= lower
            constraints += [Constraint(columns[0], upper, None), Constraint(columns[1], None, lower)]
        else:
            constraints += [Constraint(index, upper, lower) for index in columns]
    if kind == "sensitivity" and "algorithm" in data:
        raise top.fail("algorithm", "does not apply to a kind = 'sensitivity' study; [sensitivity] sets its sample")
    sensitivity = _sensitivity(top.table_at("sensitivity"), kind, objectives, constraints, named)
    alg = top.table_at("algorithm")
    algorithm = alg.get("name", str, "nsga2", allowed=ALGORITHMS)
    population = alg.get("population", int, 40, within=(4, 100000))
    generations = alg.get("generations", int, 20, within=(1, 100000))
    seed = alg.get("seed", int, 1, within=(0, 2**32 - 1))
    if sensitivity is not None:  # the run's one seed: the sample's and the bootstrap's
        seed = sensitivity.seed
    termination = alg.get("termination", str, "generations", allowed=TERMINATIONS)
    ftol = alg.get("ftol", float, 0.0025)
    hvtol = alg.get("hvtol", float, 0.001)
    period = alg.get("period", int, 30, within=(1, 100000))
    alg.done()
    for key, tol in (("ftol", ftol), ("hvtol", hvtol)):
        if not 0.0 < tol < 1.0:
            raise alg.fail(key, f"= {tol!r} is not allowed; expected a number in (0, 1)")
    if algorithm == "moead" and constraints:
        raise alg.fail(
            "name",
            "= 'moead' is not allowed with [[constraints]]: pymoo's MOEA/D has no constraint handling; "
            "use 'nsga2', 'nsga3', 'smsemoa' or 'agemoea'",
        )
    if algorithm == "agemoea" and importlib.util.find_spec("numba") is None:
        raise alg.fail(
            "name", "= 'agemoea' needs numba (pymoo's AGE-MOEA is compiled with it): pip install -e '.[agemoea]'"
        )
    if algorithm in ("nsga3", "moead") and len(objectives) < 2:
        raise alg.fail("name", f"= {algorithm!r} needs at least two objectives (reference directions)")
    uncertain = _uncertain(path, top.get("uncertain", list, []), kind, base)
    rob = top.table_at("robustness")
    robustness_samples = rob.get("samples", int, 200, within=(2, 100000))
    robustness_seed = rob.get("seed", int, 1, within=(0, 2**32 - 1))
    rob.done()
    if rob.table and not uncertain:
        raise rob.fail(next(iter(rob.table)), "needs [[uncertain]] entries: it sets the size of their sample")
    ex = top.table_at("execution")
    n_jobs = ex.get("n_jobs", (int, str), "auto")
    if not (n_jobs == "auto" or (isinstance(n_jobs, int) and 1 <= n_jobs <= 1024)):
        raise ex.fail("n_jobs", f"= {n_jobs!r} is not allowed; expected 'auto' or an integer in [1, 1024]")
    backend = ex.get("backend", str, "loky", allowed=BACKENDS)
    scheduler = ex.get("scheduler", str, "local")
    from .cluster import campaign_scheduler_allowed  # a campaign file chooses no remote machine by itself

    refused = campaign_scheduler_allowed(scheduler)
    if refused is not None:
        raise ex.fail("scheduler", f"= {scheduler!r} is not allowed: {refused}")
    chunks = ex.get("chunks_per_worker", int, None, within=(1, 64))  # None: by the evaluations' cost
    chunk_timeout = ex.get("chunk_timeout", float, None)
    if chunk_timeout is not None and not chunk_timeout > 0:
        raise ex.fail("chunk_timeout", f"= {chunk_timeout!r} is not allowed; expected a positive number of seconds")
    ex.done()
    out = top.table_at("output")
    directory = out.get("directory", str, f"reports/runs/{name}")
    cache = out.get("cache", (str, bool), "reports/cache")
    out.done()
    if cache is True:
        raise out.fail("cache", "must be a directory path, or false to disable the cache")
    top.done()
    if scenarios:
        base = replace(base, scenarios=scenarios, aggregates=tuple(named.aggregates))
    return Campaign(
        name=name,
        path=path,
        source=text,
        kind=kind,
        base=base,
        variables=variables,
        objectives=tuple(objectives),
        constraints=tuple(constraints),
        population=population,
        generations=generations,
        seed=seed,
        senses=tuple(senses),
        algorithm=algorithm,
        termination=termination,
        ftol=ftol,
        hvtol=hvtol,
        period=period,
        n_jobs=n_jobs,
        backend=backend,
        scheduler=scheduler,
        chunks_per_worker=chunks,
        chunk_timeout=chunk_timeout,
        output=Path(directory),
        cache=Path(cache) if cache else None,
        sensitivity=sensitivity,
        uncertain=uncertain,
        robustness_samples=robustness_samples,
        robustness_seed=robustness_seed,
    )


def load_campaign(path: str | os.PathLike[str]) -> Campaign:
    """Read and validate a campaign file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise CampaignError(f"{path}: cannot be read: {error}") from None
    return parse_campaign(text, path)
