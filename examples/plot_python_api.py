"""
Run a campaign from Python
==========================

:func:`study.run` runs a campaign and returns its results; every problem is an exception (bad input is a
:class:`study.CampaignError` naming the file and the key, a run that stops is ``KeyboardInterrupt``,
:class:`study.RunStopped` or a lost-worker error), not an exit status. The process model and the API are
described in the architecture pages.
"""

# %%
# A shortened campaign
# --------------------
# Campaigns are frozen: change a copy. Two generations of the quick campaign into a temporary directory,
# without the shared cache or the report. ``n_jobs="auto"`` (the default) uses the cores only where the
# evaluations pay for them; the quick campaign's sub-millisecond ones stay in this process.
import dataclasses
import shutil
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

import study

ROOT = Path(study.__file__).resolve().parents[1]
workdir = Path(tempfile.mkdtemp(prefix="study-api-"))
campaign = study.load_campaign(ROOT / "campaigns" / "quick.toml")
short = dataclasses.replace(campaign, generations=2)
results = study.run(short, out=workdir / "run", n_jobs="auto", cache=False, report=False, progress=None)
print(f"{short.name}: {len(results.pareto)} designs on the front after {len(results.history)} generations")

# %%
# The results
# -----------
# ``results.pareto`` (columns ``name [unit]``), ``results.history`` (one row per generation) and
# ``results.evaluations`` (read from ``evaluations.parquet`` on first use); :func:`study.load_run` reads the
# same from the run directory later.
again = study.load_run(workdir / "run")
assert len(again.pareto) == len(results.pareto) and again.manifest["status"] == "finished"
print("hypervolume by generation:", results.history.hypervolume.round(4).tolist())
front = results.pareto
fig, ax = plt.subplots(figsize=(5, 3.5))
ax.scatter(front["R_I [m/s^2]"], front["D_pitch [J]"], s=12)
ax.set_xlabel("R_I [m/s^2]")
ax.set_ylabel("D_pitch [J]")
ax.set_title("Front after two generations")
fig.tight_layout()
shutil.rmtree(workdir)
