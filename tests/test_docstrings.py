"""Every public module, class, function and method of the two packages carries a docstring."""

import importlib
import inspect
import pkgutil

import model
import study


def public_objects():
    for package in (model, study):
        for info in pkgutil.walk_packages(package.__path__, f"{package.__name__}."):  # the subpackages' too
            if info.name.rsplit(".", 1)[1].startswith("_"):
                continue
            module = importlib.import_module(info.name)
            yield module.__name__, module
            for name, obj in vars(module).items():
                if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                    continue
                if inspect.isfunction(obj) or inspect.isclass(obj):
                    yield f"{module.__name__}.{name}", obj
                if inspect.isclass(obj):
                    for method_name, method in vars(obj).items():
                        if not method_name.startswith("_") and inspect.isfunction(method):
                            yield f"{module.__name__}.{name}.{method_name}", method


def test_every_module_of_every_folder_is_seen():
    names = {name for name, obj in public_objects() if inspect.ismodule(obj)}
    assert {"study.campaign.parse", "study.execution.engine", "study.report.pages", "study.common.safety"} <= names


def test_every_public_object_is_documented():
    missing = [name for name, obj in public_objects() if not (obj.__doc__ or "").strip()]
    assert not missing, missing


def test_numbered_parameters_sections_name_real_arguments():
    """Where a function documents ``Parameters``, each documented name is one of its arguments."""
    for name, obj in public_objects():
        if not inspect.isfunction(obj) or "Parameters\n" not in (obj.__doc__ or ""):
            continue
        section = obj.__doc__.split("Parameters\n", 1)[1].split("\n\n    Returns", 1)[0].split("\n    Raises", 1)[0]
        arguments = set(inspect.signature(obj).parameters)
        for line in section.splitlines()[1:]:
            stripped = line.strip()
            if line.startswith("    ") and not line.startswith("        ") and " : " in stripped:
                for documented in stripped.split(" : ")[0].split(", "):
                    assert documented in arguments, f"{name}: documents {documented!r}, not an argument"
