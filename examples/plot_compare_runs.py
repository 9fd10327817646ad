"""
Compare two runs
================

The same design problem on two roads, ISO 8608 class B at 50 km/h and class C at 30 km/h: run both, load
them with :func:`study.load_run`, and compare their fronts with each objective divided by the conventional
ambulance's value on the same road (``references``), as ``python -m study compare`` does.
"""

# %%
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

import study

CAMPAIGN = """
[campaign]
name = "{name}"
kind = "optimisation"

[base]
suspension = "apr_ihps"
start = "apr_ihps_original"
road_class = "{road_class}"
speed_kmh = {speed_kmh}

[variables]
C_a = {{ low = 6.5e-11, high = 6.19e-10, scale = "log" }}
Z_A = {{ low = 1e7, high = 2e9, scale = "log" }}
Z_H = {{ low = 1e5, high = 2e9, scale = "log" }}
Z_R = {{ low = 1e5, high = 2e9, scale = "log" }}

[[objectives]]
index = "R_I"
[[objectives]]
index = "D_pitch"

[algorithm]
population = 16
generations = 3
seed = 7
"""

workdir = Path(tempfile.mkdtemp(prefix="study-example-"))


def run_campaign(name: str, road_class: str, speed_kmh: float) -> study.RunResults:
    """Write the campaign, run it with ``python -m study run`` and load the run."""
    path = workdir / f"{name}.toml"
    path.write_text(CAMPAIGN.format(name=name, road_class=road_class, speed_kmh=speed_kmh))
    out = workdir / name
    subprocess.run(
        [
            sys.executable,
            "-m",
            "study",
            "run",
            str(path),
            "--out",
            str(out),
            "--no-cache",
            "--no-report",
            "--no-progress",
            "--n-jobs",
            "1",
        ],
        check=True,
        capture_output=True,
    )
    return study.load_run(out)


runs = {"class B, 50 km/h": run_campaign("highway", "B", 50.0), "class C, 30 km/h": run_campaign("town", "C", 30.0)}

# %%
# Relative to the ACS on the same road
# ------------------------------------
# The absolute values differ by the roads' severity; divided by the ACS's, the two fronts share one scale,
# and a value below 1 is better than the conventional ambulance.
fig, ax = plt.subplots(figsize=(6, 4))
for label, run in runs.items():
    acs = run.references.set_index("configuration").loc["acs"]
    front = run.pareto.sort_values("R_I [m/s^2]")
    ax.plot(front["R_I [m/s^2]"] / acs["R_I"], front["D_pitch [J]"] / acs["D_pitch"], "o-", label=label)
ax.axvline(1.0, c="0.6", lw=0.8)
ax.axhline(1.0, c="0.6", lw=0.8)
ax.set_xlabel("R_I / ACS")
ax.set_ylabel("D_pitch / ACS")
ax.legend()
fig.tight_layout()

# %%
# The best compromise of each run
# -------------------------------
# The front's design nearest the ideal point once each objective is scaled to [0, 1] over the front (the
# report's definition), in the design variables and against the ACS.
rows = []
for label, run in runs.items():
    front = run.pareto
    objectives = front[["R_I [m/s^2]", "D_pitch [J]"]]
    span = (objectives.max() - objectives.min()).replace(0.0, 1.0)
    scaled = (objectives - objectives.min()) / span
    best = front.loc[(scaled**2).sum(axis=1).idxmin()]
    acs = run.references.set_index("configuration").loc["acs"]
    rows.append(
        {
            "run": label,
            "C_a [m^3/Pa]": best["C_a [m^3/Pa]"],
            "Z_A [kg/(s m^4)]": best["Z_A [kg/(s m^4)]"],
            "R_I / ACS": best["R_I [m/s^2]"] / acs["R_I"],
            "D_pitch / ACS": best["D_pitch [J]"] / acs["D_pitch"],
        }
    )
pd.DataFrame(rows).set_index("run")

# %%
shutil.rmtree(workdir)
