"""The Puma 560 loops end to end: convergence, the joint motion realizing the commanded
twist, and clear verdicts at joint limits and singular configurations."""

import numpy as np
import pytest
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform, RollPitchYaw

from drake_vs import Verdict, load_scenario, puma560, scenario_with, simulate
from drake_vs.arm_model import ArmModel
from drake_vs.interaction import interaction_matrix_from_features


@pytest.fixture(scope="module")
def eye_in_hand():
    return simulate("puma_eye_in_hand")


def _assert_converged(r, translation=2e-4, rotation=1e-3):
    s = r.summary
    assert s.verdict == Verdict.CONVERGED, s.reason
    assert s.final_error_norm < r.scenario.simulation.stop_tolerance
    assert s.final_translation_error < translation and s.final_rotation_error < rotation
    assert s.extra["joint_limits_hit"] == [] and s.extra["torque_limits_hit"] == []


def test_eye_in_hand_converges_to_the_desired_features_and_pose(eye_in_hand):
    _assert_converged(eye_in_hand)
    # The target was placed so that the goal is the ready configuration.
    np.testing.assert_allclose(eye_in_hand.summary.extra["final_q_deg"], np.degrees(puma560.Q_READY), atol=0.05)
    for j in range(6):
        for prefix in ("q", "qdot", "tau", "qdot_cmd"):
            assert f"{prefix}{j}" in eye_in_hand.log.columns()


def test_eye_to_hand_converges():
    r = simulate("puma_eye_to_hand")
    _assert_converged(r)
    # The camera is fixed; the object moved with the hand.
    assert np.ptp(r.log.pose_WC[:, 4:], axis=0).max() < 1e-12
    assert np.ptp(r.log.pose_WO[:, 4:], axis=0).max() > 0.01


def test_dynamic_visual_servoing_converges():
    r = simulate("puma_dynamic_vs")
    _assert_converged(r)
    # Second-order error dynamics, critically damped at 2 rad/s: faster than IBVS at lambda 0.5.
    assert r.summary.final_time < 8.0


def test_continuous_plant_converges_like_the_discrete_one():
    r = simulate(scenario_with(load_scenario("puma_eye_in_hand"), **{"robot.plant_time_step": 0.0}))
    _assert_converged(r)
    assert r.summary.extra["plant"] == "continuous"


def test_resolved_joint_motion_realizes_the_commanded_twist(eye_in_hand):
    """J_s qdot = L J_rel qdot equals L v: exactly for the IK's command (alpha = 1 away from
    limits), and up to the joint tracking error for the measured joint velocities."""
    log = eye_in_hand.log
    arm = ArmModel(eye_in_hand.scenario.robot.camera_mount(eye_in_hand.scenario.where("robot")))
    cols = log.extra_columns
    depths = log.depths
    command_errors, measured_errors = [], []
    for k in range(5, len(log.t), 20):
        q = np.array([cols[f"q{j}"][k] for j in range(6)])
        v = np.array([cols[f"qdot{j}"][k] for j in range(6)])
        qdot_cmd = np.array([cols[f"qdot_cmd{j}"][k] for j in range(6)])
        L = interaction_matrix_from_features(log.features[k], depths[k])
        J_s = L @ arm.relative_twist_jacobian(arm.context_at(q))
        target = L @ log.twist[k]
        command_errors.append(np.linalg.norm(J_s @ qdot_cmd - target) / np.linalg.norm(target))
        measured_errors.append(np.linalg.norm(J_s @ v - target) / np.linalg.norm(target))
    assert max(command_errors) < 1e-2  # J_rel at the measured q, not the commanded one
    assert np.median(measured_errors) < 0.05


def test_goal_beyond_a_joint_limit_ends_with_limit_reached():
    limits = np.degrees(puma560.QLIM).tolist()
    limits[5] = [-60.0, -40.0]  # joint 6 starts at -49.6 deg and must reach 0
    r = simulate(scenario_with(load_scenario("puma_eye_in_hand"), **{"robot.joint_limits_deg": limits,
                                                                      "simulation.duration": 10.0}))
    assert r.summary.verdict == Verdict.LIMIT_REACHED
    assert "joint 6 at its upper limit" in r.summary.reason
    assert r.summary.final_time < 5.0 and np.isfinite(r.log.features).all()
    assert 6 in r.summary.extra["joint_limits_hit"]


def test_start_at_a_wrist_singularity_ends_with_a_clear_verdict():
    base = load_scenario("puma_eye_in_hand")
    q0 = puma560.Q_READY.copy()
    q0[4] = 0.0  # joints 4 and 6 aligned
    arm = ArmModel(base.robot.camera_mount(base.where("robot")))
    X_WO = arm.X_WC(arm.context_at(q0)) @ RigidTransform(RollPitchYaw(np.radians([5, -5, 20])), [0.03, -0.02, 0.6])
    r = simulate(scenario_with(base, **{"robot.q_initial_deg": np.degrees(q0).tolist(), "robot.X_WO": Transform(X_WO),
                                        "simulation.duration": 4.0}))
    s = r.summary
    assert s.verdict in (Verdict.TIME_OUT, Verdict.LIMIT_REACHED) and not s.converged
    assert s.extra["initial_camera_jacobian_condition"] > 1e6
    assert "singular configuration" in s.reason
    assert np.isfinite(r.log.features).all() and np.isfinite(r.log.twist).all()


def test_initial_configuration_errors_name_the_field():
    from drake_vs.scenario import ScenarioError

    base = load_scenario("puma_eye_in_hand")
    with pytest.raises(ScenarioError, match=r"robot.q_initial_deg: joint 3 at -230 deg is outside its limits"):
        simulate(scenario_with(base, **{"robot.q_initial_deg": [15.0, 53.0, -230.0, 28.0, 59.0, -49.0]}))
    with pytest.raises(ScenarioError, match=r"robot.q_initial_deg: cannot project: target point"):
        simulate(scenario_with(base, **{"robot.q_initial_deg": [180.0 - 20, 53.0, -202.0, 28.0, 59.0, -49.0]}))
    with pytest.raises(ScenarioError, match=r"robot.X_WC: not used by the eye_in_hand mount"):
        scenario_with(base, **{"robot.X_WC": Transform(RigidTransform())})


def test_last_commanded_joint_rate_is_the_ik_of_the_last_twist():
    r = simulate(scenario_with(load_scenario("puma_eye_in_hand"), **{"simulation.duration": 1.0}))
    cols = r.log.extra_columns
    arm = ArmModel(r.scenario.robot.camera_mount(r.scenario.where("robot")))
    for k in (len(r.log.t) - 2, len(r.log.t) - 1):
        qdot = np.array([cols[f"qdot_cmd{j}"][k] for j in range(6)])
        q = np.array([cols[f"q{j}"][k] for j in range(6)])
        J = arm.relative_twist_jacobian(arm.context_at(q))
        assert np.linalg.norm(J @ qdot - r.log.twist[k]) < 1e-2 * np.linalg.norm(r.log.twist[k])


def test_visual_computed_torque_needs_a_frame_period():
    from drake_vs.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="controller.period: an arm scenario needs the camera's frame period"):
        scenario_with(load_scenario("puma_dynamic_vs"), **{"controller.period": 0.0})


def test_arm_log_columns_keep_pixels_and_joint_rates_apart(eye_in_hand, tmp_path):
    """log.csv of an arm run has the pixel rows v0..v3 and the joint rates qdot0..qdot5, each
    under its own name (the joint rates once overwrote the pixel columns)."""
    from drake_vs.run_log import read_log_csv

    eye_in_hand.log.write_csv(tmp_path / "log.csv")
    header = (tmp_path / "log.csv").read_text().splitlines()[0].split(",")
    assert len(header) == len(set(header))
    cols = read_log_csv(tmp_path / "log.csv")
    K = eye_in_hand.loop.believed_intrinsics
    np.testing.assert_allclose(np.column_stack([cols[f"v{i}"] for i in range(4)]),
                               K.normalized_to_pixel(eye_in_hand.log.features.reshape(-1, 4, 2))[..., 1], atol=1e-6)
    np.testing.assert_allclose(cols["qdot0"], eye_in_hand.log.extra_columns["qdot0"], atol=1e-9)


def _fast_logs(result, simulator):
    from drake_vs.log_collection import logged

    return {name: logged(signal, simulator.get_context()) for name, signal in result.loop.logs.fast.items()}


def test_a_plant_without_scene_graph_steps_like_one_with_it():
    """Nothing renders or draws the arm: the plant is built without a SceneGraph (a system less
    at every 1 kHz step).  The Puma has no collision geometry, so the steps are the same, bit
    for bit, as the plant's with a SceneGraph (which a view, here a no-op one, asks for)."""
    s = scenario_with(load_scenario("puma_eye_in_hand"), **{"simulation.duration": 0.5})
    runs = {}
    for views in (False, True):
        simulators = []
        r = simulate(s, extend=(lambda builder, ports: None) if views else None,
                     configure=lambda simulator, loop: simulators.append(simulator))
        runs[views] = r, _fast_logs(r, simulators[0])
    (bare, bare_fast), (drawn, drawn_fast) = runs[False], runs[True]
    assert bare.loop.robot.plant.geometry_source_is_registered() is False
    assert drawn.loop.robot.plant.geometry_source_is_registered() is True
    assert bare.loop.diagram.GetSubsystemByName("plant") is bare.loop.robot.plant
    assert not any(system.get_name() == "scene_graph" for system in bare.loop.diagram.GetSystems())
    columns, drawn_columns = bare.log.columns(), drawn.log.columns()
    assert columns.keys() == drawn_columns.keys() and len(columns["t"]) == 16
    for name, values in columns.items():
        np.testing.assert_array_equal(values, drawn_columns[name], err_msg=name)
    for name, (t, values) in bare_fast.items():
        assert len(t) == 501
        np.testing.assert_array_equal(t, drawn_fast[name][0])
        np.testing.assert_array_equal(values, drawn_fast[name][1], err_msg=name)


def test_each_rate_has_one_logger_with_the_samples_of_one_logger_a_signal():
    """The frame-rate signals (rows and records) share one VectorLogSink, the torque-rate ones
    another; each signal reads back what a logger of its own, added to the same diagram, logs:
    the same times and the same values, bit for bit."""
    from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

    from drake_vs.log_collection import logged
    from drake_vs.loops.protocol import LoggedSignal

    s = scenario_with(load_scenario("puma_eye_in_hand"), **{"simulation.duration": 0.5})
    T = s.controller.period
    own = {}

    def add_own_loggers(builder, ports):
        own["camera_pose"] = LogVectorOutput(ports.camera_pose, builder, publish_period=T)

    simulators = []
    r = simulate(s, extend=add_own_loggers, configure=lambda simulator, loop: simulators.append(simulator))
    context = simulators[0].get_context()
    logs = r.loop.logs
    sinks = [system for system in r.loop.diagram.GetSystems() if isinstance(system, VectorLogSink)]
    assert sorted(sink.get_name() for sink in sinks if sink not in own.values()) == ["frame_rate_log",
                                                                                       "torque_rate_log"]
    signals = [*logs.rows.values(), *logs.fast.values(),
               *(signal for record in logs.records for signal in (record.sample_time, *record.signals.values()))]
    assert all(isinstance(signal, LoggedSignal) for signal in signals)
    t, camera_pose = logged(logs.rows["camera_pose"], context)
    own_t, own_camera_pose = logged(own["camera_pose"], context)
    np.testing.assert_array_equal(t, own_t)
    np.testing.assert_array_equal(camera_pose, own_camera_pose)
    np.testing.assert_array_equal(camera_pose, r.log.pose_WC)
    # The torque-rate state against the frame-rate one: the discrete plant's state at a row time
    # is the one its last step before then gave, which the torque-rate logger shows at the first
    # torque period from the row time on.
    t_fast, x = logged(logs.fast["state"], context)
    _, x_rows = logged(logs.rows["state"], context)
    assert x.shape == (501, 12) and logged(logs.fast["torque_command"], context)[1].shape == (501, 6)
    np.testing.assert_array_equal(x[np.searchsorted(t_fast, t)], x_rows)
