"""The report stage on its own: a grid whose designs partly fail is reported with them drawn as failed, and an
error while drawing a report has its own message and exit status, says the run's results are complete and puts
the traceback in run.log, where it says it is."""

import json
import textwrap

import numpy as np
import pytest

import study.report.pages
from study import load_run
from study.cli import EXIT_REPORT_FAILED, main

# C_a from 1e-11 m^3/Pa: at the lowest capacities the accumulator's gas runs out and those designs fail
FAILING_GRID = """
[campaign]
name = "grid-fail"
kind = "grid"

[base]
suspension = "apr_ihps"
start = "apr_ihps_original"
grid = {{ n_points = 300 }}

[variables]
C_a = {{ low = 1e-11, high = 6e-10, points = 5, scale = "log" }}
Z_A = {{ low = 1e7, high = 2e9, points = 3, scale = "log" }}

[output]
directory = "{out}"
cache = false
"""


@pytest.fixture
def failing_grid(tmp_path):
    path = tmp_path / "grid.toml"
    path.write_text(textwrap.dedent(FAILING_GRID.format(out=(tmp_path / "run").as_posix())))
    return path


def test_a_grid_with_failed_designs_is_reported_with_them(failing_grid, tmp_path, capsys):
    status = main(["run", str(failing_grid), "--no-progress", "--n-jobs", "1"])
    err = capsys.readouterr().err
    assert status == 0, err
    run = load_run(tmp_path / "run")
    failed = run.evaluations.R_I.isna().to_numpy()
    assert 0 < failed.sum() < len(failed)  # the premise: some, not all, designs failed
    report = tmp_path / "run" / "report"
    assert (report / "report.pdf").is_file()
    assert sorted(p.name for p in report.glob("*contours*.png")) == [
        "02-contours-comfort.png",
        "03-contours-sws-tdf.png",
    ]
    assert "drawing 3 pages (1 process)" in err


def test_a_contour_page_draws_failed_points_as_failed(failing_grid, tmp_path):
    from study.report import figures

    main(["run", str(failing_grid), "--no-progress", "--no-report", "--n-jobs", "1"])
    ev = load_run(tmp_path / "run").evaluations
    acs = {"R_I": float(np.nanmax(ev.R_I))}
    fig = figures.contour_figure(ev, "C_a", "Z_A", {}, ["R_I", "D_bounce", "D_pitch", "D_roll"], acs, "Fig. 12")
    labels = [line.get_label() for ax in fig.axes for line in ax.get_lines()]
    assert f"failed ({int(ev.R_I.isna().sum())})" in labels


def _broken(*args, **kwargs):
    raise RuntimeError("a drawing bug")


def test_a_report_error_has_its_own_status_and_says_the_results_are_complete(
    failing_grid, tmp_path, monkeypatch, capsys
):
    monkeypatch.setattr(study.report.pages, "report_pages", _broken)
    status = main(["run", str(failing_grid), "--no-progress", "--n-jobs", "1"])
    err = capsys.readouterr().err
    assert status == EXIT_REPORT_FAILED
    run_dir = tmp_path / "run"
    assert "RuntimeError: a drawing bug" in err and "results are complete" in err
    assert f"traceback in {run_dir / 'run.log'}" in err and f"python -m study report {run_dir}" in err
    assert "nothing of this generation was stored" not in err and "Traceback" not in err
    log = (run_dir / "run.log").read_text()
    assert "report failed: RuntimeError: a drawing bug" in log and "Traceback (most recent call last)" in log
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == "finished"
    assert len(load_run(run_dir).evaluations) == 15
    # the report command says the same, with the same status
    status = main(["report", str(run_dir)])
    err = capsys.readouterr().err
    assert status == EXIT_REPORT_FAILED and "results are complete" in err
    assert log.count("Traceback (most recent call last)") < (run_dir / "run.log").read_text().count("Traceback")


def test_a_batch_keeps_one_progress_line_per_run_on_a_terminal():
    import io
    import time
    import types

    from study.execution.progress import Progress

    def fake(name):  # what the progress observer passes: the run's RunInfo and a StepRecord (or RunEnd)
        info = type(
            "Info",
            (),
            {
                "total_steps": 2,
                "started": time.perf_counter(),
                "campaign": type("C", (), {"name": name, "kind": "optimisation"}),
                "directory": f"runs/{name}",
            },
        )
        record = type(
            "Record",
            (),
            {
                "generation": 1,
                "cached": 0,
                "computed": 4,
                "n_evaluations": 4,
                "n_failed": 1,
                "history": types.MappingProxyType({"evaluations": 4, "feasible_share": 0.5, "hypervolume": 1.0}),
            },
        )
        return info, record

    a, b = fake("a"), fake("b")
    out = io.StringIO()
    progress = Progress(out, tty=True)
    progress.update(*a)
    progress.update(*b)
    progress.update(*a)  # a's line is one above b's: the cursor goes up one line and back
    text = out.getvalue()
    assert text.count("\n") == 1 and "\x1b[1Aa" not in text and "\x1b[1A\r[" in text and "\x1b[1B" in text
    progress.finish(*a)
    progress.finish(*b)
    done = out.getvalue()[len(text) :]
    assert "a: done in" in done and "4 evaluations (4 computed, 0 from cache, 1 failed)" in done
    assert done.endswith("\n") and done.count("\n") == 1  # one new line once both runs are done
