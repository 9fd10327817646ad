"""Manoeuvre definitions in campaign files: a time step that cannot resolve a manoeuvre or the ISO 2631-1 band
is a campaign error naming the file, the manoeuvre entry and the key (exit 2, nothing written)."""

import subprocess
import sys
from pathlib import Path

import pytest

from study import CampaignError, parse_campaign

SHIPPED = Path(__file__).resolve().parents[2] / "campaigns" / "transient-liftoff.toml"


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        ("speed_kmh = 30.0", "speed_kmh = 30.0\ntime_step = 0.02", "Bump.time_step = 0.02 s is not allowed"),
        ("speed_kmh = 30.0", "speed_kmh = 150.0", "does not resolve the bump crossing"),
        ('shape = "haversine"', 'shape = "sine"', "Bump.shape = 'sine'"),
    ],
)
def test_a_bad_bump_is_a_campaign_error(old, new, fragment):
    text = SHIPPED.read_text().replace(old, new, 1)
    with pytest.raises(CampaignError) as info:
        parse_campaign(text, "bad.toml")
    message = str(info.value)
    assert message.startswith("bad.toml: [manoeuvres.1] (bump)") and fragment in message


def test_a_coarse_step_exits_with_status_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(SHIPPED.read_text().replace("speed_kmh = 30.0\n", "time_step = 0.01\n", 1))
    out = subprocess.run([sys.executable, "-m", "study", "validate", str(bad)], capture_output=True, text=True)
    assert out.returncode == 2 and "time_step" in out.stderr and "[manoeuvres.1]" in out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]
