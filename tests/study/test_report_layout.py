"""Layout of the shipped campaigns' reports, on small runs of them: on every page no text overlaps another or
leaves the page (extents from a real draw), the radar has an axis per objective, and a study of the conventional
suspension shows neither the paper's PR-IHPS designs nor cylinder forces. The fair comparison's verdict page is
checked the same way."""

import re
from pathlib import Path

import pytest

from study.report import figures
from study.report.compare import _pages, comparison_tables, load_runs, verdict_tables
from study.report.data import compute_report_data
from study.report.pages import report_pages

from .test_engine import run_cli

CAMPAIGNS = Path(__file__).resolve().parents[2] / "campaigns"
SMALL = {  # campaign -> edits that keep its question and make it small
    "quick": {},
    # boxes narrowed round the ACS's springs and dampers, so that a small population has feasible designs
    "acs-design": {
        "low = 4e4, high = 2.5e5": "low = 1.1e5, high = 1.25e5",
        "low = 1e3, high = 1.2e4": "low = 2.2e3, high = 3.5e3",
        "low = 0.0, high = 1.5e5": "low = 4.5e4, high = 8e4",
    },
    "fair-prihps": {
        "low = 4e4, high = 2.5e5": "low = 1.1e5, high = 1.25e5",
        "low = 1e3, high = 1.2e4": "low = 2.2e3, high = 3.5e3",
        "low = 6.5e-11, high = 6.19e-10": "low = 1.2e-10, high = 1.8e-10",
    },
    "mission-profile": {},
    "sweep-za": {"points = 40": "points = 5"},
    "sweep-ca": {"points = 46": "points = 5"},
    "sweep-zh-zr": {"points = 41": "points = 3"},
    "sensitivity-paper": {"samples = 1024": "samples = 16", "resamples = 500": "resamples = 50"},
}


def _small(text: str, edits: dict[str, str], out: Path) -> str:
    text = re.sub(r"population = \d+", "population = 24", text)
    text = re.sub(r"generations = \d+", "generations = 3", text)
    text = re.sub(r"n_points = \d+", "n_points = 200", text)
    for old, new in edits.items():
        text = text.replace(old, new)
    text = re.sub(r'directory = "[^"]*"', f'directory = "{out.as_posix()}"', text)
    return re.sub(r'cache = "[^"]*"', "cache = false", text)


@pytest.fixture(scope="module")
def small_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("layout")
    paths = []
    for name, edits in SMALL.items():
        path = tmp / f"{name}.toml"
        path.write_text(_small((CAMPAIGNS / f"{name}.toml").read_text(), edits, tmp / name))
        if "cache" not in path.read_text():
            path.write_text(path.read_text().replace("[output]", "[output]\ncache = false"))
        paths.append(path)
    run_cli("batch", *paths, "--out", tmp, "--n-jobs", "1")
    return tmp


_DATA = {}


def _pages_of(directory: Path):
    if directory not in _DATA:
        _DATA[directory] = compute_report_data(directory)
    data = _DATA[directory]
    return data, report_pages(data)


def _problems(fig) -> list[str]:
    """:func:`study.report.figures.layout_problems` at the page size, drawn at 50 dpi (extents scale with the dpi; the
    1-pixel tolerance is then 1.4 pt)."""
    if tuple(round(x, 2) for x in fig.get_size_inches()) != figures.PAGE:
        fig.set_size_inches(*figures.PAGE)
    fig.set_dpi(50)
    return figures.layout_problems(fig)


@pytest.mark.parametrize("name", list(SMALL))
def test_no_text_overlaps_or_leaves_any_page(small_runs, name):
    _, pages = _pages_of(small_runs / name)
    problems = {}
    for stem, _, factory in pages:
        found = _problems(factory())
        if found:
            problems[stem] = found
    assert not problems, problems


def test_the_fair_comparison_pages_are_clean_and_open_with_the_verdict(small_runs):
    runs = load_runs([small_runs / "fair-prihps", small_runs / "acs-design"])
    tables = comparison_tables(runs) | verdict_tables(runs)
    pages = _pages(runs, tables)
    assert pages[0][0] == "01-verdict"
    problems = {stem: _problems(factory()) for stem, _, factory in pages}
    assert not any(problems.values()), problems
    text = " ".join(tables["verdict_pairs"].headline)
    assert "each against its own ACS" in text and "dominated" in text


def test_the_radar_has_an_axis_per_objective_and_says_the_centre_is_best(small_runs):
    data, pages = _pages_of(small_runs / "quick")
    (factory,) = [f for stem, _, f in pages if stem.endswith("radar")]
    fig = factory()
    polar = next(ax for ax in fig.axes if ax.name == "polar")
    labels = [t.get_text() for t in polar.get_xticklabels()]
    for objective in data.campaign.objectives:
        assert figures.LABELS.get(objective, objective).split(" [")[0] in labels
    assert "centre is best" in polar.get_title()


def test_an_acs_study_shows_only_its_own_references(small_runs):
    data, pages = _pages_of(small_runs / "acs-design")
    stems = [stem for stem, _, _ in pages]
    assert not any("hydraulic" in s for s in stems)
    assert set(data.tables["radar"].design) == {"acs", *data.tables["selected"].label}
    assert not [c for c in data.tables["changes"].columns if "apr_ihps" in c]


def test_mode_labels_are_never_stacked(small_runs):
    _, pages = _pages_of(small_runs / "quick")
    for stem, _, factory in pages:
        if "psd" not in stem and "mesd" not in stem:
            continue
        fig = factory()
        for ax in fig.axes:
            lines = [ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]
            labels = [t for t in ax.texts if t.get_rotation() == 90]
            assert len(labels) <= len(lines)  # one label per group of close lines, the rest joined into it
        assert not _problems(fig)
