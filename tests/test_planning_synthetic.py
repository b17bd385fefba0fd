"""Synthetic demonstrations: Simulation 1 and 2 shapes, in the Puma's reach."""

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump_typed

from drake_vs.planning.synthetic import (
    SyntheticDemonstrationError,
    generate_demonstrations,
    load_synthetic_config,
    simulation_1,
    simulation_2,
)
from drake_vs.se3 import quaternion_from_theta_u, rotation_matrix_from_quaternion


@pytest.fixture(scope="module")
def sim1():
    return generate_demonstrations(simulation_1())


def _R(theta_u):
    return rotation_matrix_from_quaternion(quaternion_from_theta_u(theta_u))


def test_simulation_1_shape(sim1):
    demos = sim1.demonstrations
    assert len(demos) == 3 and all(d.num_points == 6 for d in demos)
    for d in demos:
        np.testing.assert_allclose(np.diff(d.t), 1 / 30, atol=1e-12)
        # constant velocity: the positions are linear in time
        np.testing.assert_allclose(np.diff(d.p_CO, 2, axis=0), 0.0, atol=1e-12)
        # 60 deg about the camera's y axis: R_end R_start^T = Ry(60 deg)
        dR = _R(d.theta_u_CO[-1]) @ _R(d.theta_u_CO[0]).T
        np.testing.assert_allclose(dR[[0, 0, 2, 2], [0, 2, 0, 2]],
                                   [0.5, np.sin(np.pi / 3), -np.sin(np.pi / 3), 0.5], atol=1e-12)
        # the features are coplanar points projected by the cell's camera
        assert np.ptp(np.asarray(sim1.workcell.points_O)[:, 2]) == 0


def test_simulation_1_leaves_the_field_of_view(sim1):
    lowest_v = [d.features[..., 1].min() for d in sim1.demonstrations]
    assert min(lowest_v) < -0.5                   # a demonstration leaves the image (measured -28 px)
    mean_end = np.mean([d.features[-1, :, 1] for d in sim1.demonstrations], axis=0)
    assert mean_end.min() < 9.5                    # their mean ends beyond the 10-px bound (-9.7 px)


def test_every_frame_is_reachable_inside_joint_limits(sim1):
    """The generator's joint paths hold the object exactly on the demonstrated poses."""
    arm = sim1.workcell.arm()
    lo, hi = arm.joint_limits.T
    for d, q_path in zip(sim1.truth, sim1.joint_paths):
        assert q_path.shape == (d.num_frames, 6)
        assert np.all((q_path >= lo) & (q_path <= hi))
        for k in (0, d.num_frames // 2, d.num_frames - 1):
            X_CO = arm.X_CO(arm.context_at(q_path[k]))
            np.testing.assert_allclose(X_CO.translation(), d.p_CO[k], atol=1e-10)
            np.testing.assert_allclose(X_CO.rotation().matrix(), _R(d.theta_u_CO[k]), atol=1e-9)


def test_unreachable_demonstration_is_an_error():
    with pytest.raises(SyntheticDemonstrationError, match=r"synthetic demo 0, frame \d+ .*joint 5 .* outside"):
        generate_demonstrations(simulation_1(rotation_deg=120.0, frame_period=0.1))


def test_simulation_2_is_noisy_varied_and_reproducible():
    config = simulation_2()
    a, b = generate_demonstrations(config), generate_demonstrations(config)
    assert len(a.demonstrations) == 5
    noise = np.concatenate([(d.features - t.features).ravel() for d, t in zip(a.demonstrations, a.truth)])
    assert np.std(noise) == pytest.approx(config.pixel_noise, rel=0.1)
    assert np.array_equal(a.demonstrations[3].features, b.demonstrations[3].features)
    ends = np.array([t.p_CO[-1] for t in a.truth])
    assert np.ptp(ends, axis=0).max() > 0.003        # the demonstrations differ in translation
    assert len({d.num_frames for d in a.demonstrations}) > 1
    other = generate_demonstrations(simulation_2(check_reachability="none", seed=7))
    assert not np.array_equal(other.demonstrations[0].p_CO[:5], a.demonstrations[0].p_CO[:5])


def test_config_yaml_round_trip_and_errors(tmp_path):
    path = tmp_path / "sim1.yaml"
    path.write_text(yaml_dump_typed(simulation_1()))
    assert load_synthetic_config(path) == simulation_1()
    path.write_text("num_demonstrations: 3\npixel_nois: 1.0\n")
    with pytest.raises(SyntheticDemonstrationError, match="sim1.yaml.*pixel_nois"):
        load_synthetic_config(path)
    with pytest.raises(SyntheticDemonstrationError, match="profile: 'jerky' is not one of"):
        generate_demonstrations(simulation_1(profile="jerky"))
    with pytest.raises(SyntheticDemonstrationError, match=r"end_offsets: need 3 rows of 3"):
        generate_demonstrations(simulation_1(end_offsets=[[0, 0, 0]]))
