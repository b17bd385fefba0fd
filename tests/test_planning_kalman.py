"""RTS smoothers: equal to the batch least-squares solution of the same model; the documented
end lag of a random walk on a ramp; smoothing beats the raw mean on noisy demonstrations."""

import numpy as np
import pytest

from drake_vs.planning.kalman import SmootherModel, rts_smooth
from drake_vs.planning.preprocess import align_demonstrations
from drake_vs.planning.synthetic import generate_demonstrations, simulation_2


def batch_least_squares(y, model, dt):
    """The MAP estimate of the whole path as one stacked least-squares problem, with the
    observation matrix written out as M stacked identities per step (no mean-of-observations
    shortcut, no recursion): minimize the prior, process and measurement residuals."""
    M, K = y.shape[:2]
    yk = y.reshape(M, K, -1)
    D = yk.shape[2]
    F, h, Q = model.matrices(dt)
    s = len(h)
    n = s * D
    m0, P0 = model.prior(yk.mean(axis=0)[0], M, dt)
    I = np.eye(D)
    F_big = np.kron(F, I)
    H_big = np.kron(np.ones((M, 1)), np.kron(h[None, :], I))
    W_q = np.linalg.cholesky(np.linalg.inv(np.kron(Q, I))).T
    W_0 = np.linalg.cholesky(np.linalg.inv(np.kron(P0, I))).T
    w_r = 1.0 / np.sqrt(model.measurement_noise)
    blocks, rhs = [], []
    A = np.zeros((n, K * n))
    A[:, :n] = W_0
    blocks.append(A)
    rhs.append(W_0 @ m0.reshape(-1))
    for k in range(K):
        A = np.zeros((M * D, K * n))
        A[:, k * n:(k + 1) * n] = w_r * H_big
        blocks.append(A)
        rhs.append(w_r * yk[:, k].reshape(-1))
        if k < K - 1:
            A = np.zeros((n, K * n))
            A[:, k * n:(k + 1) * n] = -W_q @ F_big
            A[:, (k + 1) * n:(k + 2) * n] = W_q
            blocks.append(A)
            rhs.append(np.zeros(n))
    x = np.linalg.lstsq(np.vstack(blocks), np.concatenate(rhs), rcond=None)[0]
    return x.reshape(K, s, D)[:, 0]


@pytest.mark.parametrize("kind", ["random_walk", "constant_velocity"])
def test_rts_equals_batch_least_squares(kind):
    rng = np.random.default_rng(1)
    K = 40
    # Three demonstrations of two features (u, v), unit-scale values.
    y = rng.normal(size=(3, K, 2, 2)) + np.linspace(0.0, 3.0, K)[None, :, None, None]
    model = SmootherModel(kind, process_noise=0.5, measurement_noise=2.0)
    smoothed = rts_smooth(y, model, 1.0 / 30.0)
    difference = np.max(np.abs(smoothed.mean.reshape(K, -1) - batch_least_squares(y, model, 1.0 / 30.0)))
    assert difference < 1e-9, difference  # measured: 1.5e-14 (random walk), 2.7e-13 (constant velocity)


def _ramp_lag_random_walk(q, r_over_m, slope):
    """Steady-state lag of a random-walk Kalman filter on a noise-free ramp: the Riccati fixed
    point P = (1 - g)(P + q), g = (P + q)/(P + q + r/M), and the error recursion
    e+ = (1 - g)(e + slope) give e = slope (1 - g)/g."""
    P = (-q + np.sqrt(q * q + 4.0 * q * r_over_m)) / 2.0
    g = (P + q) / (P + q + r_over_m)
    return slope * (1.0 - g) / g


def test_random_walk_lags_a_ramp_at_the_end_and_constant_velocity_does_not():
    K, M, slope = 400, 3, 3.0  # px per step, like a feature moving at 90 px/s at 30 fps
    y = np.broadcast_to(slope * np.arange(K)[None, :, None], (M, K, 1)).copy()
    q, r = 1.0, 25.0
    end = rts_smooth(y, SmootherModel("random_walk", q, r), 1.0 / 30.0).mean[-1, 0]
    lag = y[0, -1, 0] - end
    assert lag == pytest.approx(_ramp_lag_random_walk(q, r / M, slope), rel=1e-9)  # 5.6 px here
    end_cv = rts_smooth(y, SmootherModel("constant_velocity", 1e3, r), 1.0 / 30.0).mean[-1, 0]
    assert abs(y[0, -1, 0] - end_cv) < 1e-6 * slope


@pytest.fixture(scope="module")
def noisy_and_true():
    generated = generate_demonstrations(simulation_2(check_reachability="none"))
    return align_demonstrations(generated.demonstrations), align_demonstrations(generated.truth)


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def test_smoothing_beats_the_raw_mean_on_noisy_demonstrations(noisy_and_true):
    """Simulation 2 (0.5 px pixel noise, 0.5 mm / 0.2 deg pose noise, M = 5): the smoothed
    reference is closer to the noise-free demonstrations' mean than the noisy mean is."""
    from drake_vs.planning.config import PlanningConfig

    noisy, truth = noisy_and_true
    config = PlanningConfig()
    dt = noisy.period
    cases = [("features", noisy.features, truth.features, config.feature_smoother),
             ("positions", noisy.p_CO, truth.p_CO, config.position_smoother),
             ("twists", noisy.twists, truth.twists, config.velocity_smoother)]
    for name, y, y_true, smoother in cases:
        raw = _rms(y.mean(axis=0) - y_true.mean(axis=0))
        smoothed = _rms(rts_smooth(y, smoother.model(), dt).mean - y_true.mean(axis=0))
        # measured: features 0.087 vs 0.119 px, positions 0.093 vs 0.125 mm, twists 0.0037 vs 0.0096
        assert smoothed < 0.85 * raw, (name, smoothed, raw)


def test_model_validation():
    with pytest.raises(ValueError, match="not one of random_walk, constant_velocity"):
        SmootherModel("spline", 1.0, 1.0)
    with pytest.raises(ValueError, match="measurement_noise must be a positive variance"):
        SmootherModel("random_walk", 1.0, 0.0)
