"""
Run a campaign and plot its front
=================================

Write a small campaign, run it with ``python -m study run`` in a temporary directory, load the results
with :func:`study.load_run` and plot the Pareto front over every design evaluated.
"""

# %%
# A tiny campaign
# ---------------
# The paper-design problem of ``campaigns/quick.toml`` (the accumulator capacity and the three valves of the
# PR-IHPS), cut down to 16 designs a generation and three generations so that it runs in seconds. Two
# objectives, the comfort index R_I and the pitch energy D_pitch; the front tyre's load variation may be no
# worse than the conventional ambulance's (``upper = "acs"``).
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

import study

CAMPAIGN = """
[campaign]
name = "tiny"
kind = "optimisation"

[base]
suspension = "apr_ihps"
start = "apr_ihps_original"
road_class = "B"
speed_kmh = 50.0

[variables]
C_a = { low = 6.5e-11, high = 6.19e-10, scale = "log" }
Z_A = { low = 1e7, high = 2e9, scale = "log" }
Z_H = { low = 1e5, high = 2e9, scale = "log" }
Z_R = { low = 1e5, high = 2e9, scale = "log" }

[[objectives]]
index = "R_I"
[[objectives]]
index = "D_pitch"

[[constraints]]
index = "gamma_TDF_front"
upper = "acs"

[algorithm]
population = 16
generations = 3
seed = 7
"""

workdir = Path(tempfile.mkdtemp(prefix="study-example-"))
campaign = workdir / "tiny.toml"
campaign.write_text(CAMPAIGN)

# %%
# Run it
# ------
# The same command a user types. ``--out`` puts the run in the temporary directory, ``--no-cache`` keeps the
# shared cache out of it, ``--no-report`` skips the PDF (``python -m study report DIR`` draws it later).
# Exit status 0 means done; 2, bad input (nothing written).
command = [
    sys.executable,
    "-m",
    "study",
    "run",
    str(campaign),
    "--out",
    str(workdir / "tiny"),
    "--no-cache",
    "--no-report",
    "--no-progress",
    "--n-jobs",
    "1",
]
finished = subprocess.run(command, capture_output=True, text=True)
print("exit status", finished.returncode)
print(finished.stderr[-600:])

# %%
# Load the results
# ----------------
# :func:`study.load_run` returns the run's tables as pandas DataFrames: ``pareto`` (columns ``name [unit]``),
# ``history``, ``references`` (the paper's configurations under the same base) and, read on first use,
# ``evaluations`` (every design, plain column names).
run = study.load_run(workdir / "tiny")
print(run.manifest["status"], "-", len(run.evaluations), "evaluations,", len(run.pareto), "on the front")
run.pareto[["R_I [m/s^2]", "D_pitch [J]", "C_a [m^3/Pa]", "Z_A [kg/(s m^4)]"]].sort_values("R_I [m/s^2]")

# %%
# Plot the front
# --------------
# Every evaluation, feasible or not, and the front; the conventional ambulance (ACS) for scale.
evaluations = run.evaluations
acs = run.references.set_index("configuration").loc["acs"]
fig, ax = plt.subplots(figsize=(6, 4))
infeasible = evaluations[~evaluations["feasible"]]
feasible = evaluations[evaluations["feasible"]]
ax.scatter(infeasible["R_I"], infeasible["D_pitch"], s=12, c="0.75", label="infeasible")
ax.scatter(feasible["R_I"], feasible["D_pitch"], s=12, c="tab:blue", label="feasible")
front = run.pareto.sort_values("R_I [m/s^2]")
ax.plot(front["R_I [m/s^2]"], front["D_pitch [J]"], "o-", c="tab:red", label="Pareto front")
ax.scatter([acs["R_I"]], [acs["D_pitch"]], marker="*", s=150, c="k", label="ACS")
ax.set_xlabel("R_I [m/s^2]")
ax.set_ylabel("D_pitch [J]")
ax.legend()
fig.tight_layout()

# %%
# The temporary directory is removed at the end.
shutil.rmtree(workdir)
