"""The plan: every constraint group holds at every step (largest violation per group, from
an independent re-evaluation), on Simulation 1 whose reference leaves the field of view and
on Simulation 2; the plan is realizable by the arm; failures name the step and the groups."""

import numpy as np
import pytest

from drake_vs import puma560
from drake_vs.planning import planner
from drake_vs.planning.config import PlanningConfig, PlanningConfigError
from drake_vs.planning.demonstrations import Demonstration
from drake_vs.planning.planner import PlanningError, make_plan
from drake_vs.planning.socp import StepProgram
from drake_vs.planning.synthetic import generate_demonstrations, simulation_1, simulation_2
from drake_vs.se3 import skew

# Largest violation allowed per group: Clarabel's tolerance is 1e-9, relative to data of order
# 1 (m, rad) and a few hundred (px).  Measured on Simulation 1 (iterative refinement off, the
# default): I-1 2.0e-10 px, C-1 3.4e-9 m, C-2 3.5e-9 m, R-1 1.7e-13 rad, cones 2.4e-13, negative
# slack 1.1e-9; I-2, I-3, C-3, R-2 and the realized I-3 exactly 0.
TOLERANCE = {"I-1": 1e-7, "I-2": 1e-7, "I-3": 1e-9, "C-1": 1e-8, "C-2": 1e-8, "C-3 linear": 1e-9,
             "C-3 angular": 1e-9, "R-1": 1e-10, "R-2": 1e-12, "cones": 1e-7, "slack negative": 1e-8,
             "I-3 realized": 0.0}


@pytest.fixture(scope="module")
def sim1():
    return generate_demonstrations(simulation_1())


@pytest.fixture(scope="module")
def plan1(sim1):
    return make_plan(sim1.demonstrations, workcell=sim1.workcell)


@pytest.fixture(scope="module")
def plan2():
    generated = generate_demonstrations(simulation_2())
    return make_plan(generated.demonstrations, workcell=generated.workcell)


def _bounds(plan):
    K = plan.workcell.intrinsics
    m = plan.config.image_margin_px
    return np.array([-0.5 + m, -0.5 + m]), np.array([K.width - 0.5 - m, K.height - 0.5 - m])


@pytest.mark.parametrize("which", ["plan1", "plan2"])
def test_every_constraint_holds_at_every_step(which, request):
    plan = request.getfixturevalue(which)
    assert all(s.status == "kSolutionFound" for s in plan.steps)
    violations = plan.max_violations()
    assert set(violations) == set(TOLERANCE)
    for group, value in violations.items():
        assert value <= TOLERANCE[group], (group, value)


def test_field_of_view_holds_on_simulation_1_whose_reference_leaves_it(plan1):
    lower, upper = _bounds(plan1)
    assert plan1.reference_features[..., 1].min() < lower[1] - 15      # the reference: -9.6 px
    assert np.all(plan1.features >= lower) and np.all(plan1.features <= upper)   # the plan: >= 9.509 px
    assert sum("I-3" in s.active for s in plan1.steps) >= 3             # the bound is what stops it (4 steps)
    # and the predicted features of every step (the SOCP's s) too
    s = np.array([step.predicted_features for step in plan1.steps]).reshape(-1, 2)
    assert np.all(s >= lower) and np.all(s <= upper)


def test_simulation_2_follows_the_reference_velocity_inside_the_envelopes(plan2):
    difference = plan2.twists[:-1] - plan2.reference_twists[:-1]
    assert np.sqrt(np.mean(difference[:, :3] ** 2)) < 2e-3      # m/s (measured 4e-4)
    assert np.sqrt(np.mean(difference[:, 3:] ** 2)) < 2e-2      # rad/s
    assert max(s.image_slack for s in plan2.steps) < 1e-6
    assert max(s.cartesian_slack for s in plan2.steps) < 1e-9
    assert np.abs(plan2.features[-1] - plan2.reference_features[-1]).max() < 3.0   # px at the goal


def test_plan_rows_are_what_the_arm_produces(plan1):
    """Each row's features are the exact projection of the object at the row's joint angles,
    and consecutive joint angles follow R-1 with the seed's flange-Jacobian form (6.33)."""
    cell = plan1.workcell
    arm = cell.arm()
    R_BC = cell.X_WC.rotation().matrix()
    for k in range(0, plan1.num_steps - 1, 6):
        context = arm.context_at(plan1.q[k])
        np.testing.assert_allclose(cell.pixels_of(arm.X_CO(context)), plan1.features[k], atol=1e-9)
        r_EO_B = puma560.dh_forward_kinematics(plan1.q[k])[:3, :3] @ cell.X_EO.translation()
        grasp = np.block([[np.eye(3), skew(r_EO_B)], [np.zeros((3, 3)), np.eye(3)]])
        qdot = np.linalg.pinv(puma560.dh_geometric_jacobian(plan1.q[k])) @ grasp @ np.kron(np.eye(2), R_BC) \
            @ plan1.twists[k]
        np.testing.assert_allclose(plan1.q[k + 1], plan1.q[k] + plan1.period * qdot, atol=1e-9)


def test_model_propagation_drifts_from_the_arm(sim1, plan1):
    """The seed's chain of Euler steps: the features, position and joints drift apart (2.8 px
    on Simulation 1), which the default kinematic propagation avoids (0 px)."""
    plan = make_plan(sim1.demonstrations, PlanningConfig(propagation="model"), workcell=sim1.workcell)
    cell, arm = plan.workcell, plan.workcell.arm()
    drift = max(np.abs(cell.pixels_of(arm.X_CO(arm.context_at(q))) - f).max() for q, f in zip(plan.q, plan.features))
    assert drift > 1.0
    assert plan.max_violations()["I-1"] < 1e-7
    # the model rows chain through I-1 exactly: xi_{k+1} = s of step k
    np.testing.assert_allclose(plan.features[1:].reshape(len(plan.steps), -1),
                               [s.predicted_features for s in plan.steps], atol=1e-12)


def test_reused_program_gives_the_fresh_programs_solution(sim1, monkeypatch):
    """Building once and updating coefficients solves the same problem as building anew."""
    captured = []
    original = StepProgram.solve

    def capture(self, data):
        captured.append(data)
        return original(self, data)

    monkeypatch.setattr(StepProgram, "solve", capture)
    config = PlanningConfig()
    make_plan(sim1.demonstrations, config, workcell=sim1.workcell)
    monkeypatch.setattr(StepProgram, "solve", original)
    arm = sim1.workcell.arm()
    bounds, weights = planner.planning_bounds(config, sim1.workcell, arm), planner.planning_weights(config, 6)
    reused = StepProgram(6, bounds, weights)
    for k in (0, 35, len(captured) - 1):
        for other in captured[k + 1:k + 3]:
            reused.solve(other)                                  # leave other coefficients in it
        a = reused.solve(captured[k])
        b = StepProgram(6, bounds, weights).solve(captured[k])
        np.testing.assert_allclose(a.twist, b.twist, atol=1e-8)
        np.testing.assert_allclose(a.features, b.features, atol=1e-6)


def test_realized_features_are_kept_in_view_by_resolving(monkeypatch):
    """At 10 Hz the one-step linearization error is larger (2.3 px): a realized feature leaves
    the bound unless the step is solved again with the bound tightened."""
    generated = generate_demonstrations(simulation_1(frame_period=0.1))
    plan = make_plan(generated.demonstrations, workcell=generated.workcell)
    assert sum(s.fov_retries for s in plan.steps) >= 1
    assert plan.max_violations()["I-3 realized"] == 0.0
    lower, upper = _bounds(plan)
    assert np.all(plan.features >= lower) and np.all(plan.features <= upper)
    monkeypatch.setattr(planner, "MAX_FOV_RETRIES", 0)
    unguarded = make_plan(generated.demonstrations, workcell=generated.workcell)
    assert unguarded.max_violations()["I-3 realized"] > 0.01


def test_infeasible_step_names_the_step_and_the_groups(sim1):
    with pytest.raises(PlanningError) as info:
        make_plan(sim1.demonstrations, PlanningConfig(image_margin_px=100.0), workcell=sim1.workcell)
    message = str(info.value)
    assert "planning step 0 (t = 0.0000 s -> 0.0333 s): Clarabel returned kInfeasibleConstraints (" in message
    assert "feasible again without: I-3 field of view, C-3 velocity limits" in message
    assert "px outside the field of view" in message


def test_start_outside_the_joint_limits_is_an_error(sim1):
    q = np.degrees(sim1.joint_paths[0][0])
    q[4] = 101.0
    with pytest.raises(PlanningError, match=r"start: joint 5 at 101.00 deg is outside .* \(R-2\)"):
        make_plan(sim1.demonstrations, PlanningConfig(q_start_deg=q.tolist()), workcell=sim1.workcell)


def test_bad_config_names_the_field(sim1):
    with pytest.raises(PlanningConfigError, match="feature_weight: give 1 or 6 values"):
        make_plan(sim1.demonstrations, PlanningConfig(feature_weight=[1.0, 2.0]), workcell=sim1.workcell)
    with pytest.raises(PlanningConfigError, match="propagation: 'euler' is not one of kinematic, model"):
        make_plan(sim1.demonstrations, PlanningConfig(propagation="euler"), workcell=sim1.workcell)


def test_demonstrations_without_pose_get_it_from_the_homography(sim1, plan1):
    bare = [Demonstration(t=d.t, features=d.features, source=d.source) for d in sim1.demonstrations]
    plan = make_plan(bare, workcell=sim1.workcell)
    np.testing.assert_allclose(plan.features, plan1.features, atol=1e-6)
