"""Design studies on top of :mod:`model`: campaigns, evaluation, optimisation, results and reports."""
