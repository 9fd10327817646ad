"""Physical constants and the fixed orderings used throughout the model."""

STANDARD_GRAVITY = 9.80665
"""Standard acceleration of gravity, m/s^2 (ISO 80000-3)."""

DOF_NAMES = ("z_s", "theta", "phi", "z_fl", "z_fr", "z_rl", "z_rr")
"""Generalised coordinates, in this order everywhere: sprung-mass bounce (m, up), pitch (rad, front down),
roll (rad, left up), and the four unsprung-mass displacements (m, up)."""

CORNERS = ("fl", "fr", "rl", "rr")
"""Corner order: front-left, front-right, rear-left, rear-right."""

N_DOF = len(DOF_NAMES)
