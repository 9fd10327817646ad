"""The README's two commands: one line each, creating or reusing a virtual environment; CI runs the second."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _top_commands():
    text = (ROOT / "README.md").read_text()
    block = text.split("```bash\n", 1)[1].split("```", 1)[0]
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
