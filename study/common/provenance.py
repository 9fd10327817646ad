"""What determines a result, derived rather than declared: the run key and the cache namespace.

A design's outputs are a function of the model's source code, of the study code that maps a design vector to a
model and its outputs to columns (:func:`evaluation_source_hash`: ``study.campaign.design`` and
``study.execution.vectorised`` and
every module of the package they import, found by parsing the imports, not listed by hand), of the numerical
libraries that execute it and of the *resolved* parameters of the base configuration (the vehicle, the
starting PR-IHPS, the road, the frequency grid, the comfort point, the manoeuvres, the scenarios, after every
default has been filled in). :func:`design_key` hashes each of these separately, so that a stale run can say
*what* changed, and :func:`namespace` hashes them together into the name of the shared cache directory.
Nothing here depends on ``MODEL_VERSION`` or on how the campaign file spells its values (``grid = {}`` and the
spelled-out defaults give the same key).
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import json
from functools import cache
from pathlib import Path
from typing import Any

__all__ = [
    "changed_entries",
    "design_key",
    "evaluation_modules",
    "evaluation_source_hash",
    "library_versions",
    "model_source_hash",
    "namespace",
]

EVALUATION_ROOTS = ("campaign/design.py", "execution/vectorised.py")
"""The study modules whose functions evaluate a design (the per-design and the vectorised path), as paths
relative to the package directory."""


@cache
def model_source_hash(package_dir: str | None = None) -> str:
    """SHA-256 (24 hex digits) of the source files of the ``model`` package (relative names and bytes).

    Parameters
    ----------
    package_dir : str, optional
        The package directory; default: the imported :mod:`model`'s.
    """
    if package_dir is None:
        import model

        package_dir = str(Path(model.__file__).resolve().parent)
    root = Path(package_dir)
    return _source_digest(root, [p for p in sorted(root.rglob("*.py")) if "__pycache__" not in p.parts])


def _source_digest(root: Path, paths: list[Path]) -> str:
    """SHA-256 (24 hex digits) of source files: each one's name relative to ``root``, then its bytes."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:24]


def _package_imports(path: Path, root: Path) -> set[Path]:
    """The source files of the package at ``root`` that the module at ``path`` imports, by parsing it:
    ``from .x import y``, ``from ..x import y``, ``from . import x``, ``from package.x import y`` and
    ``import package.x``; each with the ``__init__.py`` of every package on the way (importing a module runs
    them)."""
    package = root.name
    here = path.parent.relative_to(root).parts  # the importing module's package, below ``root``
    found: set[Path] = set()

    def add(parts: tuple[str, ...], names: tuple[str, ...] = ()) -> None:
        for k in range(len(parts) + 1):  # the packages on the way
            init = root.joinpath(*parts[:k], "__init__.py")
            if init.is_file():
                found.add(init)
        target = root.joinpath(*parts)
        if parts and target.with_suffix(".py").is_file():
            found.add(target.with_suffix(".py"))
        for name in names:  # ``from package import module``
            if target.joinpath(f"{name}.py").is_file():
                found.add(target.joinpath(f"{name}.py"))
            elif target.joinpath(name, "__init__.py").is_file():
                found.add(target.joinpath(name, "__init__.py"))

    for node in ast.walk(ast.parse(path.read_bytes())):
        if isinstance(node, ast.ImportFrom):
            module = tuple(node.module.split(".")) if node.module else ()
            if node.level:
                if node.level - 1 > len(here):
                    continue
                base = here[: len(here) - (node.level - 1)]
            elif module[:1] == (package,):
                base, module = (), module[1:]
            else:
                continue
            add(base + module, tuple(alias.name for alias in node.names))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = tuple(alias.name.split("."))
                if parts[0] == package:
                    add(parts[1:])
    return found


def evaluation_modules(package_dir: str | None = None, roots: tuple[str, ...] = EVALUATION_ROOTS) -> list[str]:
    """The ``study`` modules that take part in evaluating a design: ``roots`` and, transitively, every module of
    the package they import, with the ``__init__.py`` of each package on the way (sorted paths relative to the
    package directory, ``/``-separated).

    Parameters
    ----------
    package_dir : str, optional
        The package directory; default: the imported :mod:`study`'s.
    roots : tuple of str
        Paths of the modules to start from, relative to the package directory.
    """
    root = Path(package_dir) if package_dir is not None else Path(__file__).resolve().parents[1]
    seen: set[Path] = set()
    todo = [root / name for name in roots if (root / name).is_file()]
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        todo += [p for p in _package_imports(path, root) if p not in seen]
    return sorted(p.relative_to(root).as_posix() for p in seen)


@cache
def evaluation_source_hash(package_dir: str | None = None) -> str:
    """SHA-256 (24 hex digits) of the source of :func:`evaluation_modules` (names and bytes).

    Parameters
    ----------
    package_dir : str, optional
        The package directory; default: the imported :mod:`study`'s.
    """
    root = Path(package_dir) if package_dir is not None else Path(__file__).resolve().parents[1]
    return _source_digest(root, [root / name for name in evaluation_modules(str(root))])


def library_versions() -> dict[str, str]:
    """Versions of the libraries that compute a design's outputs: numpy, scipy, pymoo, and numba, which compiles
    the gas-law manoeuvre solver (read from its metadata: importing numba takes seconds)."""
    from importlib.metadata import version

    import numpy
    import pymoo
    import scipy

    return {
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "pymoo": pymoo.__version__,
        "numba": version("numba"),
    }


def _plain(obj: Any) -> Any:
    """A JSON-able form of (nested) dataclasses, tuples, arrays and floats; floats keep every bit (repr)."""
    import numpy as np

    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"__type__": type(obj).__name__} | {
            f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)
        }
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in sorted(obj.items())}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_plain(v) for v in obj.tolist()]
    if isinstance(obj, float | np.floating):
        return repr(float(obj))
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(_plain(obj), sort_keys=True).encode()).hexdigest()[:16]


def design_key(resolved: dict[str, Any], variables: tuple[str, ...], columns: tuple[str, ...]) -> dict[str, str]:
    """The entries that determine a design's outputs, each hashed or spelled out.

    Parameters
    ----------
    resolved : dict
        The resolved base parameters by name (dataclass instances, numbers, strings).
    variables : tuple of str
        The design variables, in order.
    columns : tuple of str
        The output columns, in order.

    Returns
    -------
    dict
        ``model_source``, ``study_source``, ``numpy``, ``scipy``, ``pymoo``, ``numba``, ``base``,
        ``variables``, ``columns``.
    """
    return {
        "model_source": model_source_hash(),
        "study_source": evaluation_source_hash(),
        **library_versions(),
        "base": _digest(resolved),
        "variables": ",".join(variables),
        "columns": _digest(list(columns)),
    }


def namespace(key: dict[str, str]) -> str:
    """The cache directory name of a design key: 24 hex digits of its hash."""
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:24]


def changed_entries(old: dict[str, str] | None, new: dict[str, str]) -> list[str]:
    """Human-readable ``name: old -> new`` for each entry of two design keys that differs."""
    old = old or {}
    names = {
        "model_source": "the model's source code",
        "study_source": "the study's evaluation code",
        "base": "the resolved base parameters",
        "variables": "the design variables",
        "columns": "the output columns",
    }
    out = []
    for k in sorted(set(old) | set(new)):
        if old.get(k) != new.get(k):
            out.append(f"{names.get(k, k)} ({old.get(k, 'absent')} -> {new.get(k, 'absent')})")
    return out
