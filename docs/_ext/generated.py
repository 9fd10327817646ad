"""Pages generated when the documentation is built, so that no number or key in them is copied by hand.

``reproduction_table.md``
    Every number the paper prints against ours, from :func:`study.reproduce.comparison_table` (what
    ``python -m study reproduce`` writes to ``comparison.csv``).
``reproduction_hypotheses.md``
    The ACS row of Table 2 under each reading of the paper that was tested, evaluated here with
    :class:`model.Evaluator` (ratios ours / paper).
``campaign_keys.md``
    Every key of a campaign file with its type, default, allowed values and unit, read from what the code
    declares: the campaign reader's own calls (recorded while the shipped campaigns are parsed), the design
    variables (:data:`study.campaign.design.VARIABLES`), the declared quantities of :class:`model.Vehicle`,
    :class:`model.ComfortPoint`, :class:`model.FrequencyGrid` and the manoeuvres
    (:data:`model.manoeuvres.MANOEUVRES`), and the scenario overrides and aggregates
    (:data:`study.campaign.scenarios.OVERRIDES`, :data:`study.campaign.scenarios.AGGREGATES`). Only the one-line
    descriptions of
    the reader's keys are written here (:data:`KEY_DESCRIPTIONS`), because the reader declares none; the build
    fails if the reader reads a key that has no description here, or if a description names a key it no longer
    reads.
``outputs.md``
    Every output a campaign may use as an objective or a constraint, with its unit.
``commands.md``
    The command line's subcommands and options, from :mod:`study.cli`'s parser, and the exit statuses.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# The campaign reader (study.campaign.parse._Reader) checks types, defaults, allowed values and integer ranges but
# carries no description and no unit: these are the only words of the reference written by hand. Keys are
# (table, key) as the reader names them, with entries of arrays of tables as "[[name]]".
KEY_DESCRIPTIONS: dict[tuple[str, str], tuple[str, str]] = {  # (table, key): (unit, description)
    ("campaign", "name"): ("", "names the run directory and the batch entry: one path component"),
    ("campaign", "kind"): (
        "",
        '"optimisation": by the [algorithm] name\'d algorithm ("nsga2", the '
        'name of runs written before, still reads); "grid": a full-factorial sweep of one or two '
        'variables; "sensitivity": global sensitivity indices over the box, by [sensitivity]',
    ),
    ("campaign", "description"): ("", "free text, shown nowhere but in the file"),
    ("base", "suspension"): ("", "the suspension the designs change"),
    ("base", "start"): ("", "paper configuration the designs start from (cylinders, pressures, valves)"),
    ("base", "arb_convention"): ("", "anti-roll bar convention of the ACS baseline that relative bounds refer to"),
    ("base", "original_reading"): ("", "reading of Appendix 2's D_B for the original APR-IHPS"),
    ("base", "road_class"): ("", "ISO 8608 road class (sets the roughness); give this or roughness"),
    ("base", "roughness"): ("m^3", "G_d(n0), the road's displacement PSD at n0; give this or road_class"),
    ("base", "speed_kmh"): ("km/h", "forward speed on the random road (and of a bump without its own)"),
    ("base", "waviness"): ("1", "exponent w of the road's spatial PSD"),
    ("base", "coherence"): ("", "left/right coherence of the wheel tracks"),
    ("base", "comfort"): ("", "the comfort point that defines R_I: the table below"),
    ("base", "grid"): ("", "analysis band and grid: the table below"),
    ("base", "lateral_acceleration"): ("m/s^2", "for phi_static and phi_static_suspension; in (0, 20]"),
    ("base", "limit_roll_angle"): ("rad", "for M_roll_limit; in (0, 0.5)"),
    ("base", "gas_temperature"): (
        "K",
        "the accumulators' gas temperature; their pressures are stated at 293.15 K (20 C), closed circuits "
        "scale both with it; in [213.15, 373.15]",
    ),
    ("base", "vehicle"): ("", "overrides of model.Vehicle fields: the table below"),
    ("variables.<variable>", "low"): ("the variable's", "lower bound, inside the variable's physical range"),
    ("variables.<variable>", "high"): ("the variable's", "upper bound, inside the variable's physical range"),
    ("variables.<variable>", "scale"): ("", '"log" optimises (or sweeps) log10 of the variable'),
    ("variables.<variable>", "points"): ("", "grid studies: number of points (required there)"),
    ("fixed", "<variable>"): ("the variable's", "a design variable held at this value"),
    ("[[manoeuvres]]", "name"): ("", "prefix of the manoeuvre's outputs, <name>.<metric>"),
    ("[[manoeuvres]]", "kind"): ("", "which manoeuvre; its parameters are the table below"),
    ("[[manoeuvres]]", "solver"): ("", '"linear": exact linear model; "nonlinear": gas law and tyre lift-off'),
    ("[[scenarios]]", "name"): ("", "lower-case letters, digits and _; prefix of the scenario's columns"),
    ("[[scenarios]]", "share"): ("any", "share of the mission time (each >= 0, a positive total)"),
    ("[[objectives]]", "index"): ("", "an output (outputs page), <scenario>.<output>, or the aggregated output"),
    ("[[objectives]]", "sense"): ("", "minimise or maximise"),
    ("[[objectives]]", "over"): ("", '"scenarios": aggregate the index over the scenarios'),
    ("[[objectives]]", "aggregate"): ("", "how (see the scenarios page); with over"),
    ("[[objectives]]", "scenarios"): ("", "aggregate over these scenarios only (their shares renormalised)"),
    ("[[constraints]]", "index"): ("", "as for an objective"),
    ("[[constraints]]", "upper"): ("the index's", "a number, a configuration name, or {relative_to, factor}"),
    ("[[constraints]]", "lower"): ("the index's", "a number, a configuration name, or {relative_to, factor}"),
    ("[[constraints]]", "over"): ("", '"scenarios": bound an aggregate over the scenarios'),
    ("[[constraints]]", "aggregate"): ("", 'as for an objective, or "all": one bound per scenario'),
    ("[[constraints]]", "scenarios"): ("", "aggregate over these scenarios only"),
    ("[[constraints]].<bound>", "relative_to"): ("", "the configuration, evaluated under the same base"),
    ("[[constraints]].<bound>", "factor"): ("1", "bound = factor x the configuration's value (positive)"),
    ("algorithm", "name"): ("", "pymoo algorithm (agemoea needs numba: the agemoea extra)"),
    ("algorithm", "population"): ("", "designs per generation"),
    ("algorithm", "generations"): ("", "generations (the most, with another termination)"),
    ("algorithm", "seed"): ("", "same seed, same front, whatever n_jobs and backend"),
    ("algorithm", "termination"): ("", "when to stop: after generations, or when ftol or hvtol holds"),
    ("algorithm", "ftol"): ("1", 'pymoo\'s objective-space tolerance (termination = "ftol"); in (0, 1)'),
    ("algorithm", "hvtol"): ("1", 'relative hypervolume change (termination = "hvtol"); in (0, 1)'),
    ("algorithm", "period"): ("", "generations over which ftol or hvtol must hold"),
    ("sensitivity", "method"): ("", "Sobol' indices (Saltelli sample) or Morris screening (elementary effects)"),
    ("sensitivity", "samples"): ("", "Sobol: base samples N, a power of 2; Morris: trajectories"),
    ("sensitivity", "seed"): ("", "seeds the sample and the bootstrap: the run's one seed"),
    ("sensitivity", "second_order"): ("", "Sobol: also S2 of each pair; N (2 D + 2) evaluations instead of N (D + 2)"),
    ("sensitivity", "confidence"): ("1", "level of the bootstrap confidence intervals; in (0.5, 1)"),
    ("sensitivity", "resamples"): ("", "bootstrap resamples of the intervals"),
    ("sensitivity", "levels"): ("", "Morris: grid levels per variable (even)"),
    ("sensitivity", "threshold"): (
        "1",
        "a variable matters if ST (Morris: mu* / the largest mu*) exceeds it; in (0, 1)",
    ),
    ("sensitivity", "indexes"): ("", "the outputs analysed (default: the objectives and constrained indexes)"),
    ("[[uncertain]]", "name"): (
        "",
        "gas_temperature (K), payload_mass (kg), payload_position (m ahead of the CG) or a model.Vehicle field",
    ),
    ("[[uncertain]]", "distribution"): ("", "uniform on [low, high]; normal or truncnormal with mean and sd"),
    ("[[uncertain]]", "low"): ("the parameter's", "physical lower bound (uniform: the range's)"),
    ("[[uncertain]]", "high"): ("the parameter's", "physical upper bound (normal: both at least 4 sd from the mean)"),
    ("[[uncertain]]", "mean"): ("the parameter's", "normal and truncnormal: the mean, within [low, high]"),
    ("[[uncertain]]", "sd"): ("the parameter's", "normal and truncnormal: the standard deviation (> 0)"),
    ("robustness", "samples"): ("", "operating points of the Latin-hypercube sample of [[uncertain]]"),
    ("robustness", "seed"): ("", "seeds that sample"),
    ("execution", "n_jobs"): ("", 'worker processes, or "auto": the cores only where a generation pays for them'),
    ("execution", "backend"): ("", 'local processes ("loky") or a dask cluster'),
    ("execution", "scheduler"): (
        "",
        'dask: "local" starts a LocalCluster, or a loopback address; others only from '
        "the command line or your own dask configuration",
    ),
    ("execution", "chunks_per_worker"): (
        "",
        "chunks of designs per worker and generation; absent: 4 where the "
        "evaluations are expensive (manoeuvres, load cases), else 1",
    ),
    ("execution", "chunk_timeout"): (
        "s",
        "a chunk that takes longer ends the run with one line naming --resume "
        "(default: 20 times the slowest generation so far, at least 30 s; 300 s "
        "before one is measured)",
    ),
    ("output", "directory"): ("", "the run directory"),
    ("output", "cache"): ("", "shared evaluation cache directory, or false for none"),
}

_TYPE_NAMES = {float: "float", int: "integer", str: "string", dict: "table", list: "array", bool: "boolean"}


def _cell(value) -> str:
    """A Markdown table cell: floats to 4 digits, ``|`` escaped, ``<`` and ``>`` outside code spans as entities
    (Markdown would read ``<name>`` as an HTML tag and show nothing)."""
    if isinstance(value, float):
        return f"{value:.4g}"
    parts = str(value).replace("|", "\\|").split("`")
    return "`".join(p if i % 2 else p.replace("<", "&lt;").replace(">", "&gt;") for i, p in enumerate(parts))


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return [*lines, ""]


def _write(out: Path, text: str) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    if not out.exists() or out.read_text() != text:
        out.write_text(text)


# --- reproduction -----------------------------------------------------------------------------------------


def write_reproduction_table(out: Path) -> None:
    from study.reproduce import comparison_table

    table = comparison_table()
    columns = ["quantity", "configuration", "convention", "paper_value", "our_value", "ratio", "unit", "source"]
    rows = [[row[c] for c in columns] for _, row in table.iterrows()]
    _write(out, "\n".join(_table(columns, rows)))


HYPOTHESIS_INDEXES = (
    "R_I",
    "gamma_SWS_front",
    "gamma_TDF_front",
    "sigma_PAD",
    "sigma_RAD",
    "D_bounce",
    "D_pitch",
    "D_roll",
)


def _hypotheses():
    """(what, evaluator) of each reading of the paper tested against Table 2's ACS row."""
    from model import ComfortPoint, Evaluator, FrequencyGrid, RoadInput

    return [
        ("as stated: class B, 50 km/h, independent tracks, CG and Wk, 0.5-80 Hz", Evaluator()),
        ("class C (4 x the PSD)", Evaluator(RoadInput.iso_class("C"))),
        ("class D (16 x the PSD)", Evaluator(RoadInput.iso_class("D"))),
        ("n0 = 1 cycle/m for G_d (100 x the PSD)", Evaluator(RoadInput(reference_wavenumber=1.0))),
        ("isotropic coherence", Evaluator(RoadInput(coherence="isotropic"))),
        ("coherent tracks", Evaluator(RoadInput(coherence="coherent"))),
        ("speed 50 m/s", Evaluator(RoadInput(speed=50.0))),
        ("band 0.1-80 Hz", Evaluator(grid=FrequencyGrid(f_min=0.1))),
        ("stretcher (pelvis Wk, head Wj)", Evaluator(comfort=ComfortPoint(kind="stretcher"))),
    ]


def write_reproduction_hypotheses(out: Path) -> None:
    from model.paper import PAPER_VALUES
    from model.system import conventional_model

    paper = {}
    for value in PAPER_VALUES:
        if value.configuration == "acs" and value.quantity in HYPOTHESIS_INDEXES:
            paper.setdefault(value.quantity, float(value.value))
    model = conventional_model(arb_convention="paper_lever")
    rows = []
    for what, evaluator in _hypotheses():
        indexes = evaluator(model).indexes
        rows.append([what, *(f"{indexes[k] / paper[k]:.2f}" for k in HYPOTHESIS_INDEXES)])
    _write(out, "\n".join(_table(["hypothesis", *HYPOTHESIS_INDEXES], rows)))


# --- campaign keys ----------------------------------------------------------------------------------------


@contextmanager
def _recorded_reads():
    """Record every ``(table, key, kinds, default, allowed, within)`` the campaign reader is asked for."""
    import study.campaign.parse as campaign

    reader = campaign._Reader
    original = reader.get
    calls = []

    def get(self, key, kinds, default=..., *, allowed=None, within=None):
        calls.append((self.where, key, kinds, default, allowed, within))
        return original(self, key, kinds, default, allowed=allowed, within=within)

    reader.get = get
    try:
        yield calls
    finally:
        reader.get = original


def _normalised(where: str, key: str, variables) -> tuple[str, str]:
    where = re.sub(r"^(manoeuvres|scenarios|objectives|constraints|uncertain)\.\d+", r"[[\1]]", where)
    where = re.sub(r"^\[\[constraints\]\]\.(upper|lower)$", "[[constraints]].<bound>", where)
    head, _, rest = where.partition(".")
    if head == "variables" and rest in variables:
        where = "variables.<variable>"
    if where == "fixed" and key in variables:
        key = "<variable>"
    return where, key


def _reader_keys() -> dict[tuple[str, str], dict]:
    """What the reader asked for, per (table, key), over every shipped campaign."""
    from study.campaign.design import VARIABLES
    from study.campaign.parse import parse_campaign
    from study.campaign.scenarios import OVERRIDES

    found: dict[tuple[str, str], dict] = {}
    calls = []
    for path in sorted((ROOT / "campaigns").glob("*.toml")):
        with _recorded_reads() as these:
            campaign = parse_campaign(path.read_text(encoding="utf-8"), path.relative_to(ROOT))
        # a default derived from the campaign's name (the run directory) is shown with the placeholder
        calls += [
            (w, k, ks, d.replace(campaign.name, "<name>") if isinstance(d, str) and campaign.name in d else d, a, i)
            for w, k, ks, d, a, i in these
        ]
    for where, key, kinds, default, allowed, within in calls:
        if where == "" and key in ("manoeuvres", "scenarios", "objectives", "constraints", "uncertain"):
            continue  # the arrays of tables themselves
        if where == "":
            continue  # top-level tables, read as tables
        if (where == "variables" and key in VARIABLES) or (where.startswith("scenarios.") and key in OVERRIDES):
            continue  # a variable's table; a scenario's [base] overrides (study.campaign.scenarios.OVERRIDES)
        found.setdefault(
            _normalised(where, key, VARIABLES),
            {"kinds": kinds, "default": default, "allowed": allowed, "within": within},
        )
    for key in READ_WHEN_PRESENT:
        if key in found:
            found[key]["default"] = None
    return found


# keys the reader reads only when they are present (so its call carries no default): optional all the same
READ_WHEN_PRESENT = (("[[constraints]]", "upper"), ("[[constraints]]", "lower"), ("fixed", "<variable>"))


def _type_name(kinds) -> str:
    kinds = kinds if isinstance(kinds, tuple) else (kinds,)
    return " or ".join(_TYPE_NAMES.get(k, k.__name__) for k in kinds)


def _default_text(default) -> str:
    if default is ...:
        return "required"
    if default is None:
        return "absent"
    if isinstance(default, str):
        return f'"{default}"'
    if isinstance(default, dict):
        return "{" + ", ".join(f'{k} = "{v}"' for k, v in default.items()) + "}" if default else "{}"
    if isinstance(default, list):
        return "[]"
    return _cell(default)


def _allowed_text(allowed, within) -> str:
    if allowed is not None:
        return ", ".join(f'"{a}"' if isinstance(a, str) else str(a) for a in allowed)
    if within is not None:
        return f"{within[0]} to {within[1]}"
    return ""


def _quantity_rows(cls) -> list[list[str]]:
    """key, type, default, allowed, unit, description of a parameter dataclass's fields."""
    from model.parameters import _interval

    rows = []
    for f in dataclasses.fields(cls):
        meta = f.metadata
        if "unit" in meta:
            rows.append([f"`{f.name}`", "float", _cell(f.default), _interval(meta), meta["unit"], meta["description"]])
        elif f.name != "kind" or cls.__name__ == "ComfortPoint":
            rows.append([f"`{f.name}`", _TYPE_NAMES.get(type(f.default), "?"), _default_text(f.default), "", "", ""])
    return rows


# fields of the model's dataclasses that are checked in code rather than declared with model.parameters.quantity:
# their allowed values and descriptions, by (class, field)
def _undeclared() -> dict[tuple[str, str], tuple[str, str]]:
    from model.manoeuvres import BUMP_SHAPES, DLC_VARIANTS

    def names(values) -> str:
        return ", ".join(f'"{v}"' for v in values)

    return {
        ("ComfortPoint", "kind"): ('"cg", "stretcher"', "the body CG (Wk, vertical) or a lying patient"),
        ("FrequencyGrid", "n_points"): ("16 to 200000", "points of the grid (spectra; indexes with method grid)"),
        ("FrequencyGrid", "spacing"): ('"log", "linear"', "spacing of the grid's points"),
        ("Bump", "shape"): (names(BUMP_SHAPES), "the bump's profile"),
        ("Bump", "sides"): ('"both", "left"', "both wheels of an axle, or the left ones only"),
        ("DoubleLaneChange", "variant"): (names(DLC_VARIANTS), "the course's geometry, or speed_kmh's timing"),
    }


def _dataclass_section(title: str, cls, note: str) -> list[str]:
    undeclared = _undeclared()
    rows = _quantity_rows(cls)
    for row in rows:
        name = row[0].strip("`")
        if (cls.__name__, name) in undeclared:
            row[3], row[5] = undeclared[(cls.__name__, name)]
    return [f"### {title}", "", note, "", *_table(["key", "type", "default", "allowed", "unit", "description"], rows)]


TABLE_ORDER = (
    "campaign",
    "base",
    "variables.<variable>",
    "fixed",
    "[[manoeuvres]]",
    "[[scenarios]]",
    "[[objectives]]",
    "[[constraints]]",
    "[[constraints]].<bound>",
    "algorithm",
    "sensitivity",
    "[[uncertain]]",
    "robustness",
    "execution",
    "output",
)


class DescriptionDrift(RuntimeError):
    """The campaign reader and :data:`KEY_DESCRIPTIONS` disagree on which keys exist."""


def campaign_keys_text() -> str:
    from model import ComfortPoint, FrequencyGrid, Vehicle
    from model.manoeuvres import MANOEUVRES
    from study.campaign.design import VARIABLES
    from study.campaign.scenarios import AGGREGATES, OVERRIDES

    found = _reader_keys()
    missing = sorted(set(found) - set(KEY_DESCRIPTIONS), key=str)
    stale = sorted(set(KEY_DESCRIPTIONS) - set(found), key=str)
    if missing or stale:
        raise DescriptionDrift(
            f"docs/_ext/generated.py KEY_DESCRIPTIONS: keys the campaign reader reads without a description: "
            f"{missing}; descriptions of keys it does not read: {stale}"
        )
    lines = []
    for table in TABLE_ORDER:
        keys = [(t, k) for (t, k) in found if t == table]
        title = table if table.startswith("[[") else f"[{table}]"
        lines += [f"### `{title}`", ""]
        if table == "variables.<variable>":
            lines += ["One inline table per design variable, named as in the table of variables below.", ""]
        if table == "[[scenarios]]":
            lines += [
                "Besides `name` and `share`, a scenario may override these keys of `[base]` (same types, defaults "
                "from `[base]`; `vehicle` is merged over the base's): " + ", ".join(f"`{k}`" for k in OVERRIDES) + ".",
                "",
            ]
        rows = []
        for t, k in keys:
            spec = found[(t, k)]
            unit, description = KEY_DESCRIPTIONS[(t, k)]
            allowed = _allowed_text(spec["allowed"], spec["within"])
            if (t, k) in (("[[objectives]]", "aggregate"), ("[[constraints]]", "aggregate")) and not allowed:
                allowed = ", ".join(f'"{a}"' for a in AGGREGATES)
            rows.append(
                [f"`{k}`", _type_name(spec["kinds"]), _default_text(spec["default"]), allowed, unit, description]
            )
        lines += _table(["key", "type", "default", "allowed", "unit", "description"], rows)
    lines += [
        "### Design variables",
        "",
        "The names `[variables]` and `[fixed]` accept "
        "(`study.campaign.design.VARIABLES`); bounds must lie in the physical range.",
        "",
    ]
    lines += _table(
        ["variable", "unit", "physical range", "suspensions", "description"],
        [
            [f"`{n}`", v.unit, f"[{v.low:g}, {v.high:g}]", ", ".join(v.suspensions), v.description]
            for n, v in VARIABLES.items()
        ],
    )
    lines += _dataclass_section(
        "`[base] comfort`", ComfortPoint, 'Fields of `model.ComfortPoint`; `kind = "cg"` uses none of the positions.'
    )
    lines += _dataclass_section("`[base] grid`", FrequencyGrid, "Fields of `model.FrequencyGrid`.")
    lines += _dataclass_section(
        "`[base] vehicle`", Vehicle, "Fields of `model.Vehicle` (Appendix 2 by default); any subset may be given."
    )
    lines += [
        "### Manoeuvre parameters",
        "",
        "A `[[manoeuvres]]` entry's other keys are the parameters of its `kind` "
        "(`model.manoeuvres.MANOEUVRES`). In a campaign, a bump without `speed_kmh` is crossed at the "
        "operating point's speed (`[base]`'s or a scenario's), not at the default below.",
        "",
    ]
    for kind, cls in MANOEUVRES.items():
        lines += _dataclass_section(f'`kind = "{kind}"` ({cls.__name__})', cls, (cls.__doc__ or "").split("\n")[0])
    return "\n".join(lines)


def write_campaign_keys(out: Path) -> None:
    _write(out, campaign_keys_text())


# --- outputs and commands ---------------------------------------------------------------------------------


def write_outputs(out: Path) -> None:
    from model import ComfortPoint
    from model.comfort import comfort_channels
    from model.indexes import INDEX_UNITS
    from model.transient import TRANSIENT_UNITS
    from study.campaign.design import STATIC_UNITS

    rows = [
        [f"`a_w_{name}`", "m/s^2", f"comfort channel, weighting {w} (comfort kind {kind})"]
        for kind in ("cg", "stretcher")
        for name, w, _ in comfort_channels(ComfortPoint(kind=kind))
    ]
    rows += [[f"`{k}`", u, "random-road index"] for k, u in INDEX_UNITS.items()]
    rows += [[f"`{k}`", u, "static handling"] for k, u in STATIC_UNITS.items()]
    rows += [
        [f"`<manoeuvre>.{k}`", u, "transient metric (which ones a manoeuvre has depends on its kind)"]
        for k, u in TRANSIENT_UNITS.items()
    ]
    _write(out, "\n".join(_table(["output", "unit", "what"], rows)))


def _commands_text() -> str:
    from study import cli

    parser = cli._parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {c.dest: c.help for c in sub._choices_actions}
    lines = []
    for name, p in sub.choices.items():
        usage = p.format_usage().replace("usage: ", "").strip()
        usage = re.sub(r"\s+", " ", usage)
        lines += [f"### `{name}`", "", helps.get(name, ""), "", "```text", usage, "```", ""]
        rows = []
        for action in p._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            flag = ", ".join(action.option_strings) or action.dest.upper()
            if action.choices and action.option_strings:
                flag += " {" + ",".join(action.choices) + "}"
            help_text = (action.help or "").replace("\n", " ")
            if not action.option_strings and not help_text:  # the parser gives positionals no help
                help_text = "positional, one or more" if action.nargs == "+" else "positional"
            if action.default not in (None, False, argparse.SUPPRESS) and action.option_strings:
                help_text += f" (default: {action.default})"
            rows.append([f"`{flag}`", help_text])
        lines += _table(["argument", "meaning"], rows)
    statuses = [
        ["0", "done (a finished run replayed from its store, too)"],
        ["1", "a lost dask cluster, or an exception that is not a model failure (the traceback is in run.log)"],
        [
            str(cli.EXIT_BAD_INPUT),
            "bad input: a campaign, option, directory or scheduler refused before anything "
            "is written; a resume whose replay does not match its checkpoint",
        ],
        [str(cli.EXIT_ALL_FAILED), "every design failed (the commonest error is named; the results are written)"],
        [str(cli.EXIT_INTERRUPTED), "interrupted (Ctrl-C); the message names the command that continues the run"],
    ]
    lines += ["### Exit status", "", *_table(["status", "meaning"], statuses)]
    return "\n".join(lines)


def write_commands(out: Path) -> None:
    _write(out, _commands_text())


def _generate(app) -> None:
    out = Path(app.srcdir) / "_generated"
    write_reproduction_table(out / "reproduction_table.md")
    write_reproduction_hypotheses(out / "reproduction_hypotheses.md")
    write_campaign_keys(out / "campaign_keys.md")
    write_outputs(out / "outputs.md")
    write_commands(out / "commands.md")


def setup(app):
    app.connect("builder-inited", _generate)
    return {"parallel_read_safe": True, "parallel_write_safe": True}


__all__ = ["KEY_DESCRIPTIONS", "campaign_keys_text", "setup"]
