"""Design studies on top of :mod:`model`: campaigns, cached parallel evaluation, NSGA-II, results, reports."""

import os as _os

# Evaluations are tiny dense problems: one BLAS thread per process is fastest (OpenBLAS's idle threads spin and
# steal the cores the workers need). These variables only help when numpy is first imported through this
# package (they keep OpenBLAS from starting its threads at all); every evaluating process also limits its pools
# with threadpoolctl (study.parallel.limit_blas_threads), which works whenever numpy was loaded.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

from .campaign import Campaign, CampaignError, load_campaign, parse_campaign  # noqa: E402
from .results import RunResults, load_run  # noqa: E402

__all__ = ["Campaign", "CampaignError", "RunResults", "load_campaign", "load_run", "parse_campaign"]
