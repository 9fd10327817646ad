"""Design studies on top of :mod:`model`: campaigns, cached parallel evaluation, NSGA-II, results, reports."""

import os as _os

# Evaluations are tiny dense problems: one BLAS thread per process is fastest (OpenBLAS's idle threads spin and
# steal the cores the workers need). These variables only help when numpy is first imported through this
# package (they keep OpenBLAS from starting its threads at all); every evaluating process also limits its pools
# with threadpoolctl (study.parallel.limit_blas_threads), which works whenever numpy was loaded.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

try:
    from .campaign import Campaign, CampaignError, load_campaign, parse_campaign
    from .results import RunResults, load_run
except KeyboardInterrupt:
    import sys as _sys

    if _sys.argv[:1] != ["-m"]:  # imported by a program: its Ctrl-C is its own
        raise
    # `python -m study` while the package loads (sys.argv[0] is "-m" until its __main__ runs): one line, no
    # traceback, as at any other moment of a command
    print("\ninterrupted before the command started; nothing was written", file=_sys.stderr)
    _os._exit(130)

__all__ = ["Campaign", "CampaignError", "RunResults", "load_campaign", "load_run", "parse_campaign"]
