"""Loading a finished (or interrupted) run back as pandas DataFrames."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

__all__ = ["RunResults", "load_run", "model_mismatch"]


def model_mismatch(manifest: dict) -> str | None:
    """A one-line warning if the run was made by another model or other numerical libraries than the ones
    installed now (its manifest's ``key`` against :func:`study.provenance.model_source_hash` and
    :func:`study.provenance.library_versions`); None if they match."""
    from .provenance import library_versions, model_source_hash

    key = manifest.get("key")
    if not isinstance(key, dict):
        return "made before runs recorded their model key: it may come from another model than the installed one"
    now = {"model_source": model_source_hash(), **library_versions()}
    changed = [f"{k} {str(key.get(k))[:12]} (now {v[:12]})" for k, v in now.items() if key.get(k) != v]
    if not changed:
        return None
    return "run made by another model or libraries than the installed ones: " + ", ".join(changed)


@dataclass(frozen=True)
class RunResults:
    """A run directory's contents.

    Attributes
    ----------
    directory : Path
    manifest : dict; ``manifest.json``, plus ``model_warning``: :func:`model_mismatch` (None if the run was
        made by the installed model)
    evaluations : DataFrame; every evaluation (generation, design, outputs, ``g_*`` constraint values,
        feasible, error)
    pareto : DataFrame; feasible non-dominated designs, columns ``name [unit]``
    history : DataFrame; per generation: evaluations, computed, cached, feasible_share, hypervolume, best_*
    references : DataFrame; outputs of the paper's configurations under the campaign's base
    """

    directory: Path
    manifest: dict
    evaluations: pd.DataFrame
    pareto: pd.DataFrame
    history: pd.DataFrame
    references: pd.DataFrame


def load_run(directory: str | os.PathLike[str]) -> RunResults:
    """Load the run in ``directory``.

    Raises
    ------
    FileNotFoundError
        If the directory holds no finished run (``manifest.json`` and ``evaluations.csv``).
    """
    d = Path(directory)
    manifest_path = d / "manifest.json"
    if not manifest_path.exists():
        raise FileNotFoundError(f"{d}: no manifest.json; not a run directory")
    manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    manifest["model_warning"] = model_mismatch(manifest)
    if not (d / "evaluations.csv").exists():
        raise FileNotFoundError(f"{d}: the run has not finished (no evaluations.csv); resume it with --resume")
    evaluations = pd.read_csv(d / "evaluations.csv", dtype={"error": object})
    evaluations["error"] = evaluations["error"].fillna("")
    return RunResults(
        d,
        manifest,
        evaluations,
        pd.read_csv(d / "pareto.csv"),
        pd.read_csv(d / "history.csv"),
        pd.read_csv(d / "references.csv"),
    )
