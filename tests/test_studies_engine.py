"""The sweep engine: executor-independent records, a streamed table that a rerun resumes, a
failing run as a record."""

import json
import math

import pytest

from drake_vs.scenario import load_scenario, scenario_with
from drake_vs.simulation import simulate
from drake_vs.studies import DaskExecutor, LocalPool, ResultsTable, Run, comparable, run_sweep
from drake_vs.studies.table import read_table


@pytest.fixture(scope="module")
def scenario():
    # A short tutorial4pts: at gain >= 0.8 it converges to 1e-3 within 8 s.
    return scenario_with(load_scenario("tutorial4pts"), **{"simulation.duration": 8.0,
                                                            "simulation.stop_tolerance": 1e-3})


def _runs(scenario, gains=(0.3, 0.5, 0.8, 1.2), depths=("current", "desired")):
    return [Run(f"g{g}-{d}", scenario, {"controller.gain": g, "controller.depth": d}, params={"gain": g})
            for g in gains for d in depths]


def test_in_process_records_are_the_single_runs_summaries(scenario):
    runs = _runs(scenario, gains=(0.5, 1.2), depths=("current",))
    outcome = run_sweep(runs, LocalPool(1), progress=False)
    assert [r["key"] for r in outcome.records] == [run.key for run in runs]
    for run, record in zip(runs, outcome.records):
        alone = simulate(scenario_with(scenario, **run.overrides)).summary
        assert record["verdict"] == alone.verdict and record["reason"] == alone.reason
        assert record["final_error_norm"] == alone.final_error_norm
        assert record["final_time"] == alone.final_time
        assert record["param.gain"] == run.params["gain"]
        assert json.loads(record["overrides"]) == {"controller.depth": "current", "controller.gain": run.params["gain"]}
        assert record["error"] == ""


def test_dask_local_cluster_and_local_pool_give_the_same_records(scenario):
    runs = _runs(scenario)
    local = run_sweep(runs, LocalPool(1), progress=False)
    # In-process workers (threads) start at once; worker processes take 10-30 s to import pydrake here.
    dask = run_sweep(runs, DaskExecutor(local_workers=2, processes=False), chunk_size=2, progress=False)
    assert [comparable(r) for r in dask.records] == [comparable(r) for r in local.records]
    assert len({r["worker"] for r in dask.records}) == 2  # both workers took runs
    assert dask.executor == "Dask LocalCluster of 2 workers (threads)"


def test_a_failing_run_is_a_record_and_the_others_run(scenario):
    runs = [Run("ok", scenario, {"controller.gain": 0.8}),
            Run("bad-gain", scenario, {"controller.gain": -1.0}),
            Run("bad-field", scenario, {"controller.gian": 1.0}),
            Run("ok2", scenario, {"controller.gain": 1.2})]
    outcome = run_sweep(runs, LocalPool(1), progress=False)
    ok, bad_gain, bad_field, ok2 = outcome.records
    assert ok["verdict"] == "converged" and ok2["verdict"] == "converged" and ok["error"] == ""
    assert bad_gain["verdict"] == "error" and "controller.gain" in bad_gain["error"] and "-1" in bad_gain["error"]
    assert bad_field["verdict"] == "error" and "controller.gian" in bad_field["error"]
    assert outcome.counts() == {"converged": 2, "error": 2}


def test_duplicate_keys_are_refused(scenario):
    with pytest.raises(ValueError, match="two runs have the key 'a'"):
        run_sweep([Run("a", scenario), Run("a", scenario)], LocalPool(1), progress=False)


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_rerun_skips_what_the_table_holds(scenario, tmp_path, suffix):
    runs = _runs(scenario, gains=(0.5, 0.8, 1.2), depths=("current",))
    path = tmp_path / f"sweep{suffix}"
    first = run_sweep(runs[:2], LocalPool(1), table=path, progress=False)
    assert first.executed == 2 and first.skipped == 0
    # An interruption can cut the journal's last line: that line's run runs again.
    table = ResultsTable(path)
    with open(table.journal, "a") as f:
        f.write('{"key": "g1.2-curr')
    again = run_sweep(runs, LocalPool(1), table=path, progress=False)
    assert again.executed == 1 and again.skipped == 2
    fresh = run_sweep(runs, LocalPool(1), progress=False)
    assert [comparable(r) for r in again.records] == [comparable(r) for r in fresh.records]
    rows = read_table(path)
    assert [row["key"] for row in rows] == [run.key for run in runs]
    if suffix == ".parquet":
        assert [row["final_error_norm"] for row in rows] == [r["final_error_norm"] for r in fresh.records]
    else:
        assert [float(row["final_error_norm"]) for row in rows] == pytest.approx(
            [r["final_error_norm"] for r in fresh.records], rel=1e-12)
    # A third run has nothing left to do.
    third = run_sweep(runs, LocalPool(1), table=path, progress=False)
    assert third.executed == 0 and third.skipped == 3
    assert all(not math.isnan(r["final_time"]) for r in third.records)
