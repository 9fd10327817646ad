"""The scale path at a size a test affords: a store of 20,000 records opens in bounded memory, and a
10,000-point grid streams its evaluations to Parquet (several row groups), loads single columns, and resumes
computing nothing. ``benchmarks/scale.py`` runs the same path at 1,000,000 evaluations."""

import io
import tracemalloc

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from study import load_run
from study.campaign.plan import plan_batch
from study.common.atomic import csv_text
from study.common.results import export_csv, load_evaluations
from study.execution.engine import Run, execute
from study.execution.observers import ResultsObserver, default_observers
from study.execution.parallel import Executor
from study.execution.store import ResultStore

N_OUT = 41  # outputs of the Z_H x Z_R grid


def test_a_large_store_opens_in_bounded_memory_and_skips_damage_across_blocks(tmp_path, monkeypatch):
    import study.execution.store

    n = 20_000
    xs = np.column_stack([np.arange(n, dtype=float), np.full(n, 0.5)])
    values = np.arange(n * N_OUT, dtype=float).reshape(n, N_OUT)
    errors = ["" if i % 1000 else f"ModelError: design {i}" for i in range(n)]
    with ResultStore(tmp_path / "s", 2, tuple(f"c{j}" for j in range(N_OUT))) as store:
        store.put_many(xs, values, errors)
    (segment,) = (tmp_path / "s").glob("*.seg")
    data = bytearray(segment.read_bytes())
    record = len(data) // n + 1  # error records are longer; the flipped byte lands inside some record's payload
    data[len(data) // 2 + record // 2] ^= 0xFF
    segment.write_bytes(bytes(data))
    monkeypatch.setattr(study.execution.store, "READ_BLOCK", 1 << 16)  # many block boundaries
    tracemalloc.start()
    store = ResultStore(tmp_path / "s", 2, tuple(f"c{j}" for j in range(N_OUT)))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert store.damaged == 1 and len(store) == n - 1
    # the index only, about 150 bytes a record: under half the records' own size (the dict of every record's
    # outputs this replaced took more than the file)
    assert peak < 200 * n and peak < 0.5 * len(data), (peak, len(data))
    found = [i for i in range(n) if store.get(xs[i]) is None]
    assert len(found) == 1
    for i in (0, 1000, n // 3, n - 1):
        if i in found:
            continue
        v, e = store.get(xs[i])
        np.testing.assert_array_equal(v, values[i])
        assert e == errors[i]
    store.close()


GRID = """
[campaign]
name = "acs-grid"
kind = "grid"
[base]
suspension = "acs"
start = "acs"
[variables]
k_arb_front = {{ low = 0.0, high = 1e5, points = {a} }}
k_arb_rear = {{ low = 0.0, high = 1e5, points = {b} }}
[[constraints]]
index = "R_I"
upper = {{ relative_to = "acs", factor = 1.0 }}
[output]
directory = "{out}"
cache = "{cache}"
"""


def _grid_run(path, out, row_group):
    # with an out directory, only an explicit cache is shared (the command line's --out wins over [output] cache)
    plan = plan_batch([path], out=out, per_campaign_out=False, n_jobs=1, cache=out.parent / "cache")
    observers = [o if not isinstance(o, ResultsObserver) else ResultsObserver(row_group) for o in default_observers()]
    run = Run(plan.runs[0], {}, observers)
    with Executor(1) as executor:
        execute([run], executor)
    return run


@pytest.mark.slow
def test_a_10000_point_grid_streams_to_parquet_and_resumes_computing_nothing(tmp_path):
    path = tmp_path / "grid.toml"
    out = tmp_path / "r"
    path.write_text(GRID.format(a=100, b=100, out=out.as_posix(), cache=(tmp_path / "cache").as_posix()))
    first = _grid_run(path, out, row_group=3000)
    assert first.computed == 10_000 and first.cached == 0
    parquet = pq.ParquetFile(out / "evaluations.parquet")
    assert parquet.metadata.num_rows == 10_000 and parquet.num_row_groups == 3
    assert not list(out.glob(".*partial"))
    ev = load_run(out).evaluations
    assert len(ev) == 10_000 and ev.generation.max() == 5 and (ev.error == "").all()
    grid = np.meshgrid(np.linspace(0, 1e5, 100), np.linspace(0, 1e5, 100), indexing="ij")
    np.testing.assert_array_equal(ev.k_arb_front, grid[0].ravel())
    np.testing.assert_array_equal(ev.k_arb_rear, grid[1].ravel())
    # a few columns alone, as the report of a large grid loads them
    some = load_evaluations(out, ["k_arb_front", "R_I", "feasible"])
    assert list(some.columns) == ["k_arb_front", "R_I", "feasible"]
    pd.testing.assert_frame_equal(some, ev[["k_arb_front", "R_I", "feasible"]])
    # evaluations.csv (a small run) holds the same values; the export command writes the same file
    csv = pd.read_csv(out / "evaluations.csv", dtype={"error": object}).fillna({"error": ""})
    pd.testing.assert_frame_equal(csv, ev, check_dtype=False)
    before = (out / "evaluations.csv").read_bytes()
    export_csv(out)
    assert (out / "evaluations.csv").read_bytes() == before
    # continuing the finished run replays it from the stores: nothing is computed, the same rows come out
    again = _grid_run(path, out, row_group=3000)
    assert again.computed == 0 and again.cached == 10_000
    pd.testing.assert_frame_equal(load_run(out).evaluations, ev)
    # and a new run directory is served entirely by the shared cache
    other = _grid_run(path, tmp_path / "other", row_group=50_000)
    assert other.computed == 0 and other.cached == 10_000
    pd.testing.assert_frame_equal(load_run(tmp_path / "other").evaluations, ev)


@settings(max_examples=150, deadline=None)
@given(
    st.integers(min_value=1, max_value=4),
    st.lists(
        st.tuples(
            st.floats(allow_nan=True, allow_infinity=True, width=64),
            st.sampled_from([0.0, 1.0, -3.0, 2.5, np.nan]),
            st.integers(min_value=-(2**62), max_value=2**62),
        ),
        min_size=1,
        max_size=30,
    ),
)
def test_csv_text_reads_back_as_pandas_own_csv_does(n_columns, rows):
    """Whatever writer :func:`csv_text` picks (pyarrow for the numeric frames it can be trusted with), pandas
    reads back the frame it reads from pandas' own ``to_csv``: the same rows, column names, column types and
    values (NaN, infinities, integral floats, a single column, a name that needs quoting)."""
    columns = {
        "x [m], y": [r[0] for r in rows],
        "z": [r[1] for r in rows],
        "generation": [r[2] for r in rows],
        "w": [r[0] * 0.5 for r in rows],
    }
    frame = pd.DataFrame(dict(list(columns.items())[:n_columns]))
    ours = pd.read_csv(io.StringIO(csv_text(frame)))
    theirs = pd.read_csv(io.StringIO(frame.to_csv(index=False)))
    pd.testing.assert_frame_equal(ours, theirs, check_exact=True)
    text = frame.assign(error="")
    assert csv_text(text) == text.to_csv(index=False, lineterminator="\n")
