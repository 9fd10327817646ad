"""The package's folders show the flow (campaign, execution, report, with what all of them need below them):
no module imports from a folder above its own, found by parsing every import of ``study``."""

import ast
from pathlib import Path

STUDY = Path(__file__).resolve().parents[1] / "study"
LAYERS = {"common": 0, "campaign": 1, "execution": 2, "report": 2}  # execution and report: neither imports the other
TOP = 3  # the command line and the API (study/*.py)


def _layer(parts: tuple[str, ...]) -> int:
    return LAYERS[parts[0]] if len(parts) > 1 and parts[0] in LAYERS else TOP


def _imports(path: Path, root: Path = STUDY):
    """(line, imported module path below ``root``) of every import of a study module in ``path``."""
    here = path.parent.relative_to(root).parts
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = here[: len(here) - (node.level - 1)]
            module = tuple(node.module.split(".")) if node.module else ()
            targets = [base + module] if module else [(*base, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "study":
            targets = [tuple(node.module.split(".")[1:]) or (node.names[0].name,)]
        elif isinstance(node, ast.Import):
            targets = [tuple(a.name.split(".")[1:]) for a in node.names if a.name.startswith("study.")]
        else:
            continue
        for target in targets:
            yield node.lineno, target


def violations(root: Path = STUDY) -> list[str]:
    """Every import in the package at ``root`` of a folder above the importing module's."""
    wrong = []
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root).parts
        own = _layer(parts)
        for line, target in _imports(path, root):
            other = _layer((*target, ""))  # a module path: its first part is its folder
            same_folder = len(parts) > 1 and target[:1] == parts[:1]
            if not same_folder and (other > own or (own == other == 2)):
                wrong.append(f"{path.relative_to(root)}:{line} imports {'.'.join(target)}")
    return wrong


def test_no_folder_of_study_imports_one_above_it_and_execution_never_imports_the_report():
    assert not violations()


def test_the_check_catches_an_import_that_runs_back_up(tmp_path):
    """The rule is not vacuous: the same check on a copy with one upward import (each of three kinds) fails."""
    import shutil

    for module, line in [
        ("execution/engine.py", "from ..report.pages import build_report\n"),
        ("common/scoring.py", "from study.campaign import parse\n"),
        ("campaign/plan.py", "    from .. import api\n"),
    ]:
        copy = tmp_path / module.replace("/", "_") / "study"
        shutil.copytree(STUDY, copy, ignore=shutil.ignore_patterns("__pycache__"))
        text = (copy / module).read_text()
        if line.startswith(" "):
            text += "\n\ndef _late():\n" + line
        else:
            text = line + text
        (copy / module).write_text(text)
        assert [v.split(":")[0] for v in violations(copy)] == [module], (module, violations(copy))
