"""Campaign validation: every kind of bad input gets one message naming the file and the key, exit 2, and no
output directory."""

import subprocess
import sys
from pathlib import Path

import pytest

from study import CampaignError, load_campaign, parse_campaign

CAMPAIGNS = sorted(Path(__file__).resolve().parents[2].joinpath("campaigns").glob("*.toml"))

GOOD = """
[campaign]
name = "t"
kind = "optimisation"
[base]
suspension = "apr_ihps"
[variables]
Z_A = { low = 1e7, high = 1e9 }
[[objectives]]
index = "R_I"
[output]
directory = "OUT"
"""


def test_shipped_campaigns_are_valid():
    names = {p.name for p in CAMPAIGNS}
    assert {"paper-design.toml", "quick.toml", "sweep-ca.toml", "sweep-za.toml", "sweep-zh-zr.toml"} <= names
    for path in CAMPAIGNS:
        load_campaign(path)


def test_the_old_kind_name_of_earlier_runs_still_reads_as_an_optimisation():
    """Run directories written before the rename keep ``kind = "nsga2"`` in their campaign.toml."""
    from dataclasses import replace

    old = parse_campaign(GOOD.replace('kind = "optimisation"', 'kind = "nsga2"'), "old.toml")
    new = parse_campaign(GOOD, "old.toml")
    assert old.kind == "optimisation" and replace(old, source=new.source) == new


def test_good_campaign_parses():
    c = parse_campaign(GOOD, "good.toml")
    assert c.variable_names == ("Z_A",) and c.objectives == ("R_I",) and c.kind == "optimisation"


BAD = [
    (
        GOOD.replace('kind = "optimisation"', 'kind = "random"'),
        ["[campaign.kind]", "'random'", "'optimisation'", "'grid'"],
    ),
    (GOOD.replace("[base]", '[base]\ncolour = "red"'), ["[base.colour]", "not a known key", "suspension"]),
    (GOOD.replace('suspension = "apr_ihps"', "suspension = 3"), ["[base.suspension]", "must be str"]),
    (GOOD.replace("low = 1e7, high = 1e9", "low = 1e9, high = 1e7"), ["[variables.Z_A.low]", "must be below high"]),
    (GOOD.replace("low = 1e7, high = 1e9", "low = -5.0, high = 1e7"), ["[variables.Z_A.low]", "physical range"]),
    (GOOD.replace("Z_A = ", "Q_X = "), ["[variables.Q_X]", "not a design variable", "C_a"]),
    (GOOD.replace('index = "R_I"', 'index = "comfort"'), ["[objectives.1.index]", "'comfort'", "'R_I'"]),
    (
        GOOD.replace("[output]", '[[constraints]]\nindex = "R_I"\n[output]'),
        ["[constraints.1.upper]", "upper or a lower"],
    ),
    (
        GOOD.replace("[output]", '[[constraints]]\nindex = "R_I"\nupper = "bmw"\n[output]'),
        ["[constraints.1.upper]", "'acs'"],
    ),
    (
        GOOD.replace("[output]", '[[constraints]]\nindex = "R_I"\nupper = 1.0\nlower = 2.0\n[output]'),
        ["[constraints.1.lower]", "exceeds upper"],
    ),
    (GOOD.replace("[output]", "[algorithm]\npopulation = 2\n[output]"), ["[algorithm.population]", "[4, 100000]"]),
    (GOOD.replace("[output]", '[execution]\nbackend = "spark"\n[output]'), ["[execution.backend]", "'loky'", "'dask'"]),
    (GOOD.replace("[base]", '[base]\ncoherence = "partial"'), ["[base.coherence]", "'isotropic'"]),
    (GOOD.replace("[base]", "[base]\nspeed_kmh = -10.0"), ["[base.speed_kmh]", "RoadInput.speed"]),
    (GOOD.replace("[base]", "[base]\nroughness = -1e-4"), ["[base.roughness]", "RoadInput.roughness"]),
    (GOOD.replace("[base]", '[base]\nroughness = 1e-4\nroad_class = "C"'), ["[base.roughness]", "both given"]),
    (
        GOOD.replace("[base]", "[base]\nlateral_acceleration = -5.0"),
        ["[base.lateral_acceleration]", "-5.0 m/s^2", "(0, 20]"],
    ),
    (
        GOOD.replace("[base]", "[base]\ngas_temperature = -20.0"),
        ["[base.gas_temperature]", "-20.0 K", "absolute temperature in [213.15, 373.15] K"],
    ),
    (GOOD.replace("[base]", "[base]\ngrid = { f_min = 10.0, f_max = 1.0 }"), ["[base.grid]", "f_max"]),
    (GOOD.replace("[base]", "[base]\ngrid = { points = 10 }"), ["[base.grid]", "points"]),
    (
        GOOD.replace('suspension = "apr_ihps"', 'suspension = "acs"\nstart = "acs"'),
        ["[variables.Z_A]", "does not apply"],
    ),
    (GOOD.replace('kind = "optimisation"', 'kind = "grid"'), ["[variables.Z_A.points]", "required for a grid"]),
    (GOOD.replace('[[objectives]]\nindex = "R_I"\n', ""), ["[objectives]", "at least one objective"]),
    (GOOD.replace("[output]", "[fixed]\nZ_A = 1e8\n[output]"), ["[fixed.Z_A]", "also a design variable"]),
    ("this is = not toml [", ["not valid TOML"]),
    (
        GOOD.replace("[output]", '[[manoeuvres]]\nname = "stop"\nkind = "skid"\n[output]'),
        ["[manoeuvres.1.kind]", "'skid'", "'braking'"],
    ),
    (
        GOOD.replace("[output]", '[[manoeuvres]]\nname = "stop"\nkind = "braking"\npeak_deceleration = -2.0\n[output]'),
        ["[manoeuvres.1] (braking)", "Braking.peak_deceleration = -2 m/s^2"],
    ),
    (
        GOOD.replace("[output]", '[[manoeuvres]]\nname = "stop"\nkind = "braking"\ngrip = 1.0\n[output]'),
        ["[manoeuvres.1] (braking)", "no parameter 'grip'"],
    ),
    (GOOD.replace("[output]", '[[manoeuvres]]\nname = "Stop!"\nkind = "braking"\n[output]'), ["[manoeuvres.1.name]"]),
    (
        GOOD.replace("[output]", '[[manoeuvres]]\nname = "s"\nkind = "bump"\nsolver = "euler"\n[output]'),
        ["[manoeuvres.1.solver]", "'nonlinear'"],
    ),
    (GOOD.replace('index = "R_I"', 'index = "stop.pitch_peak"'), ["[objectives.1.index]", "'stop.pitch_peak'"]),
    (
        GOOD.replace("[base]", "[base]\nvehicle = { mass = 3.0 }"),
        ["[base.vehicle]", "no parameter 'mass'", "sprung_mass"],
    ),
    (
        GOOD.replace("[base]", "[base]\nvehicle = { sprung_mass = -3.0 }"),
        ["[base.vehicle]", "Vehicle.sprung_mass = -3 kg"],
    ),
]


@pytest.mark.parametrize(("text", "fragments"), BAD, ids=[f[0] for _, f in BAD])
def test_bad_campaigns_are_rejected_with_file_and_key(text, fragments):
    with pytest.raises(CampaignError) as info:
        parse_campaign(text, "bad.toml")
    message = str(info.value)
    assert message.startswith("bad.toml: ")
    for fragment in fragments:
        assert fragment in message, message


@pytest.mark.parametrize("command", ["run", "validate"])
def test_cli_exits_2_and_writes_nothing_on_bad_input(tmp_path, command):
    out = tmp_path / "out"
    bad = tmp_path / "bad.toml"
    bad.write_text(BAD[3][0].replace("OUT", out.as_posix()))
    args = [sys.executable, "-m", "study", command, str(bad)] + (["--out", str(out)] if command == "run" else [])
    run = subprocess.run(args, capture_output=True, text=True, check=False)
    assert run.returncode == 2
    assert str(bad) in run.stderr and "[variables.Z_A.low]" in run.stderr
    assert run.stderr.count("\n") == 1  # one message, no traceback
    assert not out.exists()


def test_cli_rejects_an_unreadable_file(tmp_path):
    run = subprocess.run(
        [sys.executable, "-m", "study", "run", str(tmp_path / "missing.toml")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 2 and "missing.toml: cannot be read" in run.stderr


def test_manoeuvre_metrics_become_outputs():
    text = GOOD.replace(
        "[output]",
        '[[manoeuvres]]\nname = "stop"\nkind = "braking"\n[[manoeuvres]]\nname = "dlc"\n'
        'kind = "double_lane_change"\n[output]',
    ).replace('index = "R_I"', 'index = "stop.pitch_peak"')
    c = parse_campaign(text, "m.toml")
    assert c.objectives == ("stop.pitch_peak",)
    from study.campaign.design import output_units

    units = output_units(c.base.comfort_point(), c.base.manoeuvre_objects())
    assert units["stop.pitch_peak"] == "rad" and units["stop.pelvis_vertical_vdv"] == "m/s^1.75"
    assert "dlc.roll_peak" in units and "dlc.roll_steady" not in units


def test_vehicle_overrides_reach_the_model():
    from study.campaign.design import DesignContext

    c = parse_campaign(GOOD.replace("[base]", "[base]\nvehicle = { sprung_mass = 3800.0, cg_height = 1.2 }"), "v.toml")
    ctx = DesignContext(c.base, c.variable_names)
    assert ctx.model([3e8]).vehicle.sprung_mass == 3800.0
    assert ctx.base.paper_model("acs").vehicle.cg_height == 1.2
