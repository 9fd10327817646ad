"""Design variables and the base configuration: from a design vector to a model and all its indexes.

A design vector sets named physical quantities on top of a base configuration. Every variable has a unit and
a physical range (checked when a campaign is validated); the campaign's bounds must lie inside it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from model import ComfortPoint, Evaluator, FrequencyGrid, ParameterError, RoadInput, Vehicle
from model.errors import ModelError
from model.hydraulics import CHARGE_TEMPERATURE, cylinder_from_areas
from model.indexes import INDEX_UNITS
from model.manoeuvres import Manoeuvre, manoeuvre_from_dict
from model.paper import configuration
from model.statics import steady_roll, suspension_roll_moment
from model.system import LinearModel, conventional_model, interconnected_model
from model.transient import TRANSIENT_UNITS, metric_names, simulate, transient_metrics

from ..common.provenance import design_key, namespace

__all__ = ["FAILURES", "VARIABLES", "BaseConfig", "DesignContext", "Variable", "output_units"]

# the exceptions that make a design *failed* (NaN outputs, the message kept); any other one is a programming error
FAILURES = (ModelError, ParameterError, np.linalg.LinAlgError)


@dataclass(frozen=True)
class Variable:
    """A design variable: unit, physical range, which suspensions it applies to, and what it is."""

    unit: str
    low: float
    high: float
    suspensions: tuple[str, ...]
    description: str


_APR = ("apr_ihps",)
_BOTH = ("acs", "apr_ihps")
VARIABLES: dict[str, Variable] = {
    "C_a": Variable("m^3/Pa", 1e-12, 1e-7, _APR, "accumulator capacity (sets V_p at the design's pressures)"),
    # valves and dampers: up to where the mode labels are tested continuous (docs/model.md, "Mode labels"); beyond
    # (valves over about 7e9, dampers near 4e4 N s/m) the cylinders lock, slow overdamped body creep modes take
    # the same energy shares as the oscillating body modes and a mode's identity is no longer defined
    "Z_A": Variable("kg/(s m^4)", 0.0, 5e9, _APR, "accumulator valve loss coefficient"),
    "Z_H": Variable("kg/(s m^4)", 0.0, 5e9, _APR, "T (head-side) chamber valve loss coefficient"),
    "Z_R": Variable("kg/(s m^4)", 0.0, 5e9, _APR, "B (rod-side) chamber valve loss coefficient"),
    "P_p": Variable("Pa", 1e4, 1e8, _APR, "accumulator pre-charge pressure"),
    "V_p": Variable("m^3", 1e-6, 1e-1, _APR, "accumulator pre-charge gas volume"),
    "P_bar": Variable("Pa", 1e4, 1e8, _APR, "mean circuit pressure"),
    "eta_f": Variable("1", 0.05, 20.0, _APR, "front area ratio S_fB / S_fT (rear T area kept)"),
    "eta_r": Variable("1", 0.05, 20.0, _APR, "rear area ratio S_rB / S_rT"),
    "mu": Variable("1", 0.05, 20.0, _APR, "area ratio S_fT / S_rT"),
    "k_s_front": Variable("N/m", 1e3, 1e7, _BOTH, "front spring rate"),
    "k_s_rear": Variable("N/m", 1e3, 1e7, _BOTH, "rear spring rate"),
    "c_s_front": Variable("N s/m", 0.0, 2e4, _BOTH, "front damping coefficient"),
    "c_s_rear": Variable("N s/m", 0.0, 2e4, _BOTH, "rear damping coefficient"),
    "k_arb_front": Variable("N m/rad", 0.0, 1e7, ("acs",), "front anti-roll bar rate"),
    "k_arb_rear": Variable("N m/rad", 0.0, 1e7, ("acs",), "rear anti-roll bar rate"),
}

# design variables that set one field of the vehicle, the accumulator or the PR-IHPS directly
VEHICLE_FIELDS = {
    "k_s_front": "spring_rate_front",
    "k_s_rear": "spring_rate_rear",
    "c_s_front": "damping_front",
    "c_s_rear": "damping_rear",
    "k_arb_front": "arb_rate_front",
    "k_arb_rear": "arb_rate_rear",
}
ACCUMULATOR_FIELDS = {"P_p": "precharge_pressure", "V_p": "precharge_volume", "P_bar": "mean_pressure"}
VALVE_FIELDS = {"Z_A": "accumulator_valve", "Z_H": "head_valve", "Z_R": "rod_valve"}


def _fields_of(values: dict[str, float], mapping: dict[str, str]) -> dict[str, float]:
    """The dataclass field changes ``{field: value}`` of the variables in ``values`` that ``mapping`` names."""
    return {field_name: values[name] for name, field_name in mapping.items() if name in values}


STATIC_UNITS = {"M_roll_limit": "N m", "phi_static": "rad", "phi_static_suspension": "rad", "C_a": "m^3/Pa"}


def output_units(comfort: ComfortPoint, manoeuvres: list[tuple[str, str, Manoeuvre]] = ()) -> dict[str, str]:
    """Every quantity a design evaluation reports, with its unit, in a fixed order: the comfort channels, the
    random-road indexes, the static handling, and ``<manoeuvre name>.<metric>`` for each manoeuvre."""
    from model.comfort import comfort_channels

    units = {f"a_w_{name}": "m/s^2" for name, _, _ in comfort_channels(comfort)}
    units |= INDEX_UNITS | STATIC_UNITS
    for name, _, manoeuvre in manoeuvres:
        units |= {f"{name}.{metric}": TRANSIENT_UNITS[metric] for metric in metric_names(manoeuvre)}
    return units


@dataclass(frozen=True)
class BaseConfig:
    """Everything a design does not change (campaign section ``[base]``)."""

    suspension: str = "apr_ihps"
    start: str = "apr_ihps_optimized"
    arb_convention: str = "paper_lever"
    original_reading: str = "adopted_ratios"
    road_class: str | None = "B"
    roughness: float | None = None
    speed_kmh: float = 50.0
    waviness: float = 2.0
    coherence: str = "independent"
    comfort: dict[str, Any] = field(default_factory=lambda: {"kind": "cg"})
    grid: dict[str, Any] = field(default_factory=dict)
    lateral_acceleration: float = 5.0
    limit_roll_angle: float = 0.0436
    gas_temperature: float = CHARGE_TEMPERATURE  # K; the accumulators' pressures are stated (charged) at 20 C
    fixed: dict[str, float] = field(default_factory=dict)
    manoeuvres: tuple[dict[str, Any], ...] = ()
    vehicle: dict[str, float] = field(default_factory=dict)
    scenarios: tuple[Any, ...] = ()  # study.campaign.scenarios.Scenario: operating points evaluated besides the base
    aggregates: tuple[tuple[str, str, tuple[str, ...]], ...] = ()  # (kind, output, scenarios or () for all)

    def vehicle_parameters(self) -> Vehicle:
        """Appendix 2's vehicle with the ``[base] vehicle`` overrides (field names of :class:`model.Vehicle`)."""
        return Vehicle(**self.vehicle)

    def paper_model(self, name: str) -> LinearModel:
        """One of the paper's configurations on this base's vehicle and conventions, at its gas temperature
        (:meth:`at_gas_temperature`)."""
        return self.at_gas_temperature(self.charged_model(name))

    def charged_model(self, name: str) -> LinearModel:
        """One of the paper's configurations on this base's vehicle and conventions, its accumulators as
        charged (at :data:`model.hydraulics.CHARGE_TEMPERATURE`): what design variables are stated against."""
        return configuration(
            name,
            vehicle=self.vehicle_parameters(),
            arb_convention=self.arb_convention,
            original_reading=self.original_reading,
        )

    def at_gas_temperature(self, model: LinearModel) -> LinearModel:
        """``model`` (its accumulators as charged) at this base's ``gas_temperature``: closed circuits, whose
        pressures scale with the absolute temperature (:meth:`model.Accumulator.at_gas_temperature`); an ACS,
        or the charge temperature, unchanged."""
        if model.prihps is None or self.gas_temperature == CHARGE_TEMPERATURE:
            return model
        accumulator = model.prihps.accumulator.at_gas_temperature(self.gas_temperature)
        return interconnected_model(model.vehicle, model.prihps.replace(accumulator=accumulator))

    def manoeuvre_objects(self) -> list[tuple[str, str, Manoeuvre]]:
        """``(name, solver, manoeuvre)`` of each ``[[manoeuvres]]`` entry; a bump whose entry gives no
        ``speed_kmh`` is crossed at this base's (:func:`study.campaign.scenarios.with_speed`)."""
        from .scenarios import with_speed

        out = []
        for spec in self.manoeuvres:
            params = {k: v for k, v in with_speed(spec, self.speed_kmh).items() if k not in ("name", "solver")}
            out.append((spec["name"], spec.get("solver", "linear"), manoeuvre_from_dict(params)))
        return out

    def transient_comfort(self) -> ComfortPoint:
        """Stretcher points of the transient patient channels: the comfort point if it is a stretcher, else the
        default stretcher."""
        point = self.comfort_point()
        return point if point.kind == "stretcher" else ComfortPoint(kind="stretcher")

    def road(self) -> RoadInput:
        """The campaign's road input."""
        speed = self.speed_kmh / 3.6
        kw = {"speed": speed, "waviness": self.waviness, "coherence": self.coherence}
        if self.roughness is not None:
            return RoadInput(roughness=self.roughness, **kw)
        return RoadInput.iso_class(self.road_class or "B", **kw)

    def comfort_point(self) -> ComfortPoint:
        """The comfort point that defines R_I."""
        return ComfortPoint(**self.comfort)

    def frequency_grid(self) -> FrequencyGrid:
        """The analysis band and grid."""
        return FrequencyGrid(**self.grid)

    def start_model(self) -> LinearModel:
        """The paper configuration the designs start from, as charged (:meth:`charged_model`)."""
        return self.charged_model(self.start)


class DesignContext:
    """Builds and evaluates designs of one base configuration and one ordered list of variables.

    Parameters
    ----------
    base : BaseConfig
    variables : sequence of str, names from :data:`VARIABLES`
    """

    def __init__(self, base: BaseConfig, variables: tuple[str, ...]) -> None:
        overlap = set(base.fixed) & set(variables)
        if overlap:
            raise ValueError(f"variables {sorted(overlap)} are both fixed and designed")
        self.base = base
        self.variables = tuple(variables)
        self.evaluator = Evaluator(
            base.road(), base.frequency_grid(), base.comfort_point(), base.vehicle_parameters(), method="adaptive"
        )
        self.manoeuvres = base.manoeuvre_objects()
        self.transient_comfort = base.transient_comfort()
        self.outputs = output_units(self.evaluator.comfort, self.manoeuvres)
        self.columns = tuple(self.outputs)
        start = base.start_model()
        self.start_vehicle = start.vehicle  # the vehicle and PR-IHPS (None: an ACS) the designs change
        self.start_prihps = start.prihps
        self._key: dict[str, str] | None = None
        self.scenarios = tuple(base.scenarios)
        self.points: list[DesignContext] = []  # distinct operating points: the base (0), then the scenarios'
        if self.scenarios:
            self._init_scenarios()

    def _init_scenarios(self) -> None:
        """The operating points of the scenarios (each distinct one once), the roughness-scaled ones
        (:func:`study.campaign.scenarios.scaled_outputs`) and the columns ``<scenario>.<output>``,
        ``<kind>(<output>)``."""
        from .scenarios import aggregate_column, roughness_ratio

        plain = replace(self.base, scenarios=(), aggregates=())
        self.points = [DesignContext(plain, self.variables)]
        self.point_of: dict[str, int] = {}
        self.point_names = ["base"]
        for s in self.scenarios:
            b = s.apply(plain)
            j = next((k for k, c in enumerate(self.points) if c.base == b), None)
            if j is None:
                self.points.append(DesignContext(b, self.variables))
                self.point_names.append(s.name)
                j = len(self.points) - 1
            self.point_of[s.name] = j
        self.donors: dict[int, tuple[int, float]] = {}  # point -> (point it scales, roughness ratio)
        for j, c in enumerate(self.points):
            for i in range(j):
                ratio = None if i in self.donors else roughness_ratio(self.points[i].base, c.base)
                if ratio is not None:
                    self.donors[j] = (i, ratio)
                    break
        self.shares = np.array([s.share for s in self.scenarios], dtype=float)
        outputs = dict(self.outputs)
        for s in self.scenarios:
            outputs |= {f"{s.name}.{k}": u for k, u in self.points[self.point_of[s.name]].outputs.items()}
        for kind, index, subset in self.base.aggregates:
            first = self.points[self.point_of[subset[0] if subset else self.scenarios[0].name]]
            outputs[aggregate_column(kind, index, subset)] = first.outputs[index]
        self.outputs = outputs
        self.columns = tuple(outputs)

    def combine(self, compute) -> dict[str, Any]:
        """Every output of a scenario campaign from ``compute(j)``, the outputs (by name; floats or arrays)
        of operating point ``j`` of :attr:`points`: the base's under their names, each scenario's as
        ``<scenario>.<output>``, and the aggregates; a roughness-scaled point is not computed."""
        from .scenarios import aggregate_column, aggregate_values, scaled_outputs

        per: dict[int, dict[str, Any]] = {}
        for j in range(len(self.points)):
            scaled = None
            if j in self.donors:
                i, ratio = self.donors[j]
                scaled = scaled_outputs(per[i], ratio)
            per[j] = scaled if scaled is not None else compute(j)
        values = dict(per[0])
        for s in self.scenarios:
            values |= {f"{s.name}.{k}": v for k, v in per[self.point_of[s.name]].items()}
        for kind, index, subset in self.base.aggregates:
            chosen = [s for s in self.scenarios if not subset or s.name in subset]
            raw = [per[self.point_of[s.name]][index] for s in chosen]
            columns = np.column_stack([np.atleast_1d(np.asarray(v, dtype=float)) for v in raw])
            combined = aggregate_values(kind, columns, np.array([s.share for s in chosen]), index)
            values[aggregate_column(kind, index, subset)] = combined if np.ndim(raw[0]) else float(combined[0])
        return values

    def resolved(self) -> dict[str, Any]:
        """The base parameters after every default is filled in: what a design's outputs depend on besides
        the design vector (dataclass instances, numbers and strings); with scenarios, also each scenario's
        name, share and resolved parameters, and the aggregates."""
        b = self.base
        out = {
            "suspension": b.suspension,
            "arb_convention": b.arb_convention,
            "vehicle": self.start_vehicle,
            "prihps": self.start_prihps,
            "road": self.evaluator.road,
            "grid": self.evaluator.grid,
            "comfort": self.evaluator.comfort,
            "evaluation_method": self.evaluator.method,
            "lateral_acceleration": b.lateral_acceleration,
            "limit_roll_angle": b.limit_roll_angle,
            "fixed": dict(b.fixed),
            **({"gas_temperature": b.gas_temperature} if b.gas_temperature != CHARGE_TEMPERATURE else {}),
            "manoeuvres": [(name, solver, m) for name, solver, m in self.manoeuvres],
            "transient_comfort": self.transient_comfort,
        }
        if self.scenarios:
            out["scenarios"] = [
                (s.name, s.share, self.points[self.point_of[s.name]].resolved()) for s in self.scenarios
            ]
            out["aggregates"] = [[kind, index, list(subset)] for kind, index, subset in b.aggregates]
        return out

    def key(self) -> dict[str, str]:
        """What determines the evaluation of a design vector, entry by entry
        (:func:`study.common.provenance.design_key`): the model's source, the library versions, the resolved base."""
        if self._key is None:
            self._key = design_key(self.resolved(), self.variables, self.columns)
        return self._key

    def fingerprint(self) -> str:
        """Hash of :meth:`key`: the shared cache's namespace (directory name)."""
        return namespace(self.key())

    def model(self, x: np.ndarray) -> LinearModel:
        """The model of design vector ``x`` (values of :attr:`variables`, in their units)."""
        values = dict(self.base.fixed) | dict(zip(self.variables, (float(v) for v in x), strict=True))
        vehicle = self.start_vehicle.replace(**_fields_of(values, VEHICLE_FIELDS))
        if self.base.suspension == "acs":
            return conventional_model(vehicle, arb_convention=self.base.arb_convention)
        p = self.start_prihps
        acc = p.accumulator.replace(**_fields_of(values, ACCUMULATOR_FIELDS))
        if "C_a" in values:
            acc = acc.with_capacity(values["C_a"])
        acc = acc.at_gas_temperature(self.base.gas_temperature)  # the design as charged, working at this base's
        changes: dict[str, Any] = {"accumulator": acc} | _fields_of(values, VALVE_FIELDS)
        if {"eta_f", "eta_r", "mu"} & values.keys():
            ratios = p.area_ratios
            eta_f, eta_r, mu = (values.get(k, ratios[k]) for k in ("eta_f", "eta_r", "mu"))
            s_rt = p.rear.t_area
            changes["front"] = cylinder_from_areas(mu * s_rt, eta_f * mu * s_rt)
            changes["rear"] = cylinder_from_areas(s_rt, eta_r * s_rt)
        return interconnected_model(vehicle, p.replace(**changes))

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, str]:
        """All outputs of design ``x`` in :attr:`columns` order, and an error message ("" if none).

        A failed evaluation (one of :data:`FAILURES`: an invalid parameter, an unstable system, an accumulator
        that bottoms out, no static equilibrium) returns NaN outputs and the exception's message. Any other
        exception is a programming error and propagates.
        """
        where = [""]
        transients: dict = {}

        def point(j: int) -> dict[str, float]:
            where[0] = f" (scenario {self.point_names[j]})" if j else ""
            c = self.points[j]
            return c._outputs(c.model(x), transients)

        try:
            values = self.combine(point) if self.scenarios else self._outputs(self.model(x))
            return np.array([values[c] for c in self.columns], dtype=float), ""
        except FAILURES as error:
            return np.full(len(self.columns), np.nan), f"{type(error).__name__}{where[0]}: {error}"

    def _outputs(self, model: LinearModel, transients: dict | None = None) -> dict[str, float]:
        """Every output of ``model`` under this base. ``transients`` (shared by the operating points of one
        design or one reference) keeps each manoeuvre's metrics by what determines them - the vehicle (load
        case), the manoeuvre (a scenario's speed may change it), the solver, the patient's points - so that
        scenarios differing only in road, speed or weighting simulate a manoeuvre once."""
        values = dict(self.evaluator(model).indexes)
        values["M_roll_limit"] = suspension_roll_moment(model, self.base.limit_roll_angle)
        roll = steady_roll(model, self.base.lateral_acceleration)
        values["phi_static"], values["phi_static_suspension"] = roll.body, roll.suspension
        values["C_a"] = model.prihps.accumulator.capacity if model.prihps is not None else float("nan")
        transients = {} if transients is None else transients
        for name, solver, manoeuvre in self.manoeuvres:
            key = (self.start_vehicle, self.base.gas_temperature, manoeuvre, solver, self.transient_comfort)
            if key not in transients:
                transients[key] = transient_metrics(simulate(model, manoeuvre, self.transient_comfort, solver=solver))
            values |= {f"{name}.{k}": v for k, v in transients[key].items()}
        return values

    def reference(self, name: str) -> dict[str, float]:
        """Outputs of one of the paper's configurations under this base (road, grid, comfort, statics) and,
        with scenarios, under each scenario (every column of :attr:`columns`)."""
        if self.scenarios:
            transients: dict = {}
            return self.combine(lambda j: self.points[j]._outputs(self.points[j].base.paper_model(name), transients))
        return self._outputs(self.base.paper_model(name))
