"""
Evaluate the paper's configurations
===================================

The model without a campaign: :class:`model.Evaluator` on the paper's three configurations, the
conventional ambulance (ACS), the original APR-IHPS and the optimised one of Table 1, and their indexes
relative to the ACS.
"""

# %%
import matplotlib.pyplot as plt
import numpy as np

from model import Evaluator
from model.paper import CONFIGURATIONS, configuration

evaluator = Evaluator()  # class B road, 50 km/h, independent tracks, 0.5-80 Hz, the body CG
results = {name: evaluator(configuration(name)) for name in CONFIGURATIONS}

# %%
# The modes of the optimised design: label, undamped frequency, damping ratio.
for mode in results["apr_ihps_optimized"].modes:
    print(f"{mode.label:14s} {mode.frequency_hz:7.3f} Hz  zeta = {mode.damping_ratio:.3f}")

# %%
# Indexes relative to the ACS
# ---------------------------
indexes = ["R_I", "sigma_PAD", "sigma_RAD", "D_bounce", "D_pitch", "D_roll", "gamma_SWS_front", "gamma_TDF_front"]
acs = results["acs"].indexes
fig, ax = plt.subplots(figsize=(7, 3.5))
width = 0.4
x = np.arange(len(indexes))
for i, name in enumerate(["apr_ihps_original", "apr_ihps_optimized"]):
    ratios = [results[name].indexes[k] / acs[k] for k in indexes]
    ax.bar(x + (i - 0.5) * width, ratios, width, label=name)
ax.axhline(1.0, c="k", lw=0.8)
ax.set_xticks(x, indexes, rotation=30, ha="right")
ax.set_ylabel("value / ACS")
ax.legend()
fig.tight_layout()
