"""The region-of-attraction sweep on the sweep engine: every record is the run simulated on its
own (a fresh diagram from the perturbed start), whatever the executor."""

import math

import numpy as np

from drake_vs.analysis.region import SweepSpec, perturbed_X_CO, region_runs, run_sweep
from drake_vs.scenario import derive_geometry, load_scenario, scenario_with
from drake_vs.se3 import pose_vector_from_rigid_transform
from drake_vs.simulation import simulate
from drake_vs.studies import DaskExecutor

TUTORIAL = load_scenario("tutorial4pts")
SPEC = SweepSpec(rolls_deg=(0.0, 60.0, 180.0), depth_ratios=(0.7, 1.5), random_samples=3, seed=5,
                 depth_modes=("current", "desired"), stop_tolerance=1e-3, duration=10.0)


def _alone(record):
    """The run of one record, simulated from scratch (its own scenario, loop and start)."""
    scenario = scenario_with(TUTORIAL, **{"simulation.stop_tolerance": 1e-3, "simulation.duration": 10.0,
                                          "controller.depth": record.depth_mode})
    geometry = derive_geometry(scenario)
    X_WC0 = geometry.X_WO @ perturbed_X_CO(geometry.X_CO_desired, record.perturbation).inverse()
    return simulate(scenario, initial_pose_WC=pose_vector_from_rigid_transform(X_WC0)).summary


def test_region_records_are_the_runs_simulated_alone():
    result = run_sweep(TUTORIAL, SPEC, processes=1, progress=None)
    assert [r.index for r in result.records] == list(range(2 * (6 + 3)))
    classes = set()
    for record in result.records:
        alone = _alone(record)
        assert record.reason == alone.reason
        assert record.final_time == alone.final_time
        assert record.final_error_norm == alone.final_error_norm or (
            math.isnan(record.final_error_norm) and math.isnan(alone.final_error_norm))
        classes.add(record.run_class)
    assert {"converged", "camera_retreat"} <= classes


def test_region_sweep_on_dask_is_the_in_process_sweep():
    one = run_sweep(TUTORIAL, SPEC, processes=1, progress=None)
    dask = run_sweep(TUTORIAL, SPEC, executor=DaskExecutor(local_workers=2, processes=False), chunk_size=4,
                     progress=None)
    assert [(r.index, r.depth_mode, r.perturbation, r.run_class, r.reason, r.final_time) for r in one.records] == \
        [(r.index, r.depth_mode, r.perturbation, r.run_class, r.reason, r.final_time) for r in dask.records]


def test_a_start_behind_the_camera_needs_no_run():
    spec = SweepSpec(rolls_deg=(), depth_ratios=(), random_samples=0)
    scenario = scenario_with(TUTORIAL, **{"simulation.duration": 1.0})
    runs, immediate = region_runs(scenario, SweepSpec(rolls_deg=(0.0,), depth_ratios=(-0.5, 1.0),
                                                      depth_modes=("current",)))
    assert [r.run_class for r in immediate] == ["features_lost"] and "behind the camera" in immediate[0].reason
    assert [run.params["index"] for run in runs] == [1] and spec.perturbations() == []
    np.testing.assert_allclose(np.linalg.norm(runs[0].initial_pose_WC[:4]), 1.0)
