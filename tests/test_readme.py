"""The README: its two commands (one line each, creating or reusing a virtual environment; CI runs the second),
and everything it names resolves: every link, every file or directory of the project, every command and option
of the command line. Not its layout."""

import re
from pathlib import Path

from study.cli import _parser

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")

# the project's top-level entries a path in the README may start with
TOP = ("model", "study", "campaigns", "tests", "benchmarks", "docs", "examples", ".ci", "reports")
# what the README names as output: written by a run or a docs build, not in a checkout (git ignores them)
GENERATED = ("reports/runs", "reports/cache", "docs/_build")


def _top_commands():
    block = README.split("```bash\n", 1)[1].split("```", 1)[0]
    return [line for line in block.splitlines() if line.strip()]


def test_the_readme_starts_with_two_one_line_commands_in_a_virtual_environment():
    run, test = _top_commands()
    for line in (run, test):
        assert line.startswith("python3 -m venv .venv && .venv/bin/pip install ")
        assert " pip install" not in line.replace(".venv/bin/pip install", "")  # nothing installed globally
    assert run.endswith(".venv/bin/python -m study run campaigns/quick.toml")
    assert test.endswith(".venv/bin/python -m pytest")


def test_ci_runs_the_readme_test_command():
    _, test = _top_commands()
    assert test in (ROOT / ".ci" / "run").read_text().splitlines()


def test_every_link_resolves_to_a_file_or_directory_of_the_project():
    links = re.findall(r"\]\(([^)\s]+)\)", README)
    assert links, "the README links into the docs"
    for target in links:
        assert not target.startswith(("http://", "https://")), f"{target}: the README links only into the project"
        path = target.split("#", 1)[0]
        assert (ROOT / path).exists(), f"README links to {target}, which does not exist"


def test_every_path_named_exists_or_is_output_the_project_writes():
    top = "|".join(re.escape(t) for t in TOP)
    names = set(re.findall(rf"(?<![\w./-])((?:{top})/[\w./*-]*\w)", README))
    assert "campaigns/quick.toml" in names
    for name in sorted(names):
        if name.startswith(GENERATED):
            continue
        assert list(ROOT.glob(name)), f"README names {name}, which does not exist"
    assert (ROOT / "reports").is_dir()  # where the generated output goes


def test_every_command_and_option_named_is_one_of_the_command_line():
    parser = _parser()
    commands = next(a for a in parser._actions if a.dest == "command").choices
    options = {"--help"} | {o for p in commands.values() for a in p._actions for o in a.option_strings}
    named = set(re.findall(r"python -m study (\w+)", README)) - {"COMMAND"}
    assert {"run", "export"} <= named
    assert named <= set(commands), f"unknown commands: {named - set(commands)}"
    flags = set(re.findall(r"(?<![\w-])--[a-z][a-z-]*", README))
    assert {"--no-report", "--no-progress"} <= flags
    assert flags <= options, f"options the command line does not have: {flags - options}"
