"""The kinematic tracking harness, and the measurement behind the gain-unit decision: the
seed's lambda = 0.75 / 0.1 are per control sample (docs/planning.md, "The gain's unit")."""

import numpy as np
import pytest

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.planning import make_plan, plan_trajectory_source
from drake_vs.planning.kinematic_tracking import track_kinematically
from drake_vs.planning.kinematics import ObjectKinematics
from drake_vs.planning.planner import Plan
from drake_vs.planning.synthetic import SIX_POINTS, generate_demonstrations, simulation_1
from drake_vs.planning.trajectory import SEED_GAINS_PER_SAMPLE, seed_gains
from drake_vs.planning.workcell import eye_to_hand_workcell

T = 1 / 30


@pytest.fixture(scope="module")
def sim1_plan():
    generated = generate_demonstrations(simulation_1())
    return make_plan(generated.demonstrations, workcell=generated.workcell)


def _resting_plan(K=10):
    """A plan that holds the object still at the cell's start configuration."""
    cell = eye_to_hand_workcell(points_O=SIX_POINTS)
    state = ObjectKinematics(cell.arm(), cell.intrinsics, cell.points_O).state(cell.q_guess)
    rows = lambda a: np.repeat(np.asarray(a)[None], K, axis=0)  # noqa: E731
    zeros = np.zeros((K, 3))
    return Plan(t=np.arange(K) * T, features=rows(state.pixels), twists=np.zeros((K, 6)), p_CO=rows(state.p_CO),
                theta_u_CO=zeros, depths=rows(state.depths), q=rows(state.q), reference_features=rows(state.pixels),
                reference_p_CO=rows(state.p_CO), reference_twists=np.zeros((K, 6)), workcell=cell)


@pytest.mark.parametrize("per_sample", [0.25, 0.75, 1.5])
def test_a_small_offset_contracts_by_one_minus_the_per_sample_gain(per_sample):
    """Linearized, the sampled law holding qdot over T gives e_k+1 = (1 - k T) e_k: the
    closed-form contraction of the error, checked on a resting plan from a start 1e-5 rad off."""
    plan = _resting_plan()
    run = track_kinematically(plan, (per_sample / T, per_sample / T), period=T, extra=0.0,
                              q_start=plan.q[0] + 1e-5 * np.array([1.0, -1.0, 0.5, 1.0, 1.0, -1.0]))
    e = run.errors.reshape(len(run.t), -1)
    ratios = e[1:6] / e[:5]
    big = np.abs(e[:5]) > 1e-3 * np.abs(e[0]).max()
    np.testing.assert_allclose(ratios[big], 1.0 - per_sample, atol=2e-3)


def test_the_harness_tracks_the_plan_and_the_raw_reference_leaves_the_image(sim1_plan):
    """Per-sample gains (22.5, 3 /s): the plan is tracked in view and settles; the raw
    reference takes features above the image (seed Fig. 6.11's comparison)."""
    run = track_kinematically(sim1_plan, seed_gains(T))
    assert run.error_at(sim1_plan.t[-1] + 1.0) < 0.05
    assert run.lowest_v() > 9.5 - 0.05
    assert track_kinematically(sim1_plan, seed_gains(T), source="reference").lowest_v() < -0.5


def test_the_seed_gains_are_per_sample(sim1_plan):
    """The two readings of lambda = 0.75 / 0.1, on Simulation 1's plan with the seed's 10 %
    calibration error on all four intrinsics (section 6.5.3).  Measured (docs/planning.md):
    per sample 0.97 px RMS, 0.19 px one second after the plan's end; per second 8.8 px RMS,
    18.7 px (the error the feed-forward through a wrong L_hat accumulates, which 0.1 /s cannot
    remove).  Without calibration error the per-second reading ends 1.0 px off, per sample
    0.012 px."""
    K = sim1_plan.workcell.intrinsics
    believed = CameraIntrinsics(fx=1.1 * K.fx, fy=1.1 * K.fy, cx=1.1 * K.cx, cy=1.1 * K.cy, width=K.width,
                                height=K.height)
    after = sim1_plan.t[-1] + 1.0
    per_sample = track_kinematically(sim1_plan, seed_gains(T), believed=believed)
    per_second = track_kinematically(sim1_plan, SEED_GAINS_PER_SAMPLE, believed=believed)
    assert per_sample.error_at(after) < 0.5 and per_sample.rms_during_plan() < 2.0
    assert per_second.error_at(after) > 10.0 and per_second.rms_during_plan() > 5.0
    nominal = track_kinematically(sim1_plan, SEED_GAINS_PER_SAMPLE)
    assert nominal.error_at(after) > 0.5 > 0.05 > track_kinematically(sim1_plan, seed_gains(T)).error_at(after)


def test_the_trajectory_source_defaults_to_the_seed_gains_at_the_plans_period():
    plan = _resting_plan(K=20)
    context = (diagram := plan_trajectory_source(plan)).CreateDefaultContext()
    gain = diagram.GetOutputPort("gain")
    for t, expected in ((0.0, 0.75 / T), (0.6 * plan.duration, 0.75 / T), (0.9 * plan.duration, 0.1 / T),
                        (5.0, 0.1 / T)):
        context.SetTime(t)
        assert gain.Eval(context)[0] == pytest.approx(expected, rel=1e-12)
    assert seed_gains(0.04) == pytest.approx((18.75, 2.5))
    with pytest.raises(ValueError, match="period must be positive"):
        seed_gains(0.0)
