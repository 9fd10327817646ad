"""Design studies on top of :mod:`model`: campaigns, cached parallel evaluation, optimisers, results, reports.

The Python API (:mod:`study.api`): ``study.run(path)``, ``study.run_batch(paths)``, ``study.load_campaign(path)``,
``study.load_run(directory)``. Its names are imported on first use, so that a worker process, which needs only
the evaluation modules, does not import pandas or the optimisers.
"""

import os as _os

# Evaluations are tiny dense problems: one BLAS thread per process is fastest (OpenBLAS's idle threads spin and
# steal the cores the workers need). These variables only help when numpy is first imported through this
# package (they keep OpenBLAS from starting its threads at all); every evaluating process also limits its pools
# with threadpoolctl (study.execution.parallel.limit_blas_threads), which works whenever numpy was loaded.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

_API = {
    "Campaign": "campaign.parse",
    "CampaignError": "common.errors",
    "load_campaign": "campaign.parse",
    "parse_campaign": "campaign.parse",
    "RunResults": "common.results",
    "load_run": "common.results",
    "run": "api",
    "run_batch": "api",
    "RunStopped": "api",
}
__all__ = sorted(_API)


def __getattr__(name: str):
    """The API's names, imported on first use (module docstring)."""
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'study' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f"study.{module}"), name)
    globals()[name] = value
    return value
