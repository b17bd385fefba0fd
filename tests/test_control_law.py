import numpy as np
import pytest

from drake_vs.control_law import (
    DepthMode,
    PseudoInverse,
    estimated_interaction_matrix,
    ibvs_twist,
    pseudo_inverse_apply,
    saturate_twist,
)
from drake_vs.interaction import interaction_matrix


def _features(rng, n=4):
    s = rng.uniform(-0.3, 0.3, 2 * n)
    return s, rng.uniform(0.5, 2.0, n), s + rng.normal(scale=0.05, size=2 * n), rng.uniform(0.5, 2.0, n)


def test_plain_pseudo_inverse_equals_moore_penrose(rng):
    for n in (3, 4, 7):
        L = rng.normal(size=(2 * n, 6))
        e = rng.normal(size=2 * n)
        x, cond = pseudo_inverse_apply(L, e)
        np.testing.assert_allclose(x, np.linalg.pinv(L) @ e, atol=1e-12)
        assert cond == pytest.approx(np.linalg.cond(L))
    # Rank-deficient: the minimum-norm least-squares solution, condition inf.
    L = rng.normal(size=(8, 6))
    L[:, 5] = L[:, 4]
    e = rng.normal(size=8)
    x, cond = pseudo_inverse_apply(L, e)
    np.testing.assert_allclose(x, np.linalg.pinv(L) @ e, atol=1e-9)
    assert cond > 1e12


def test_damped_pseudo_inverse_closed_form(rng):
    L = rng.normal(size=(8, 6))
    e = rng.normal(size=8)
    mu = 0.3
    x, _ = pseudo_inverse_apply(L, e, PseudoInverse.DAMPED, mu)
    np.testing.assert_allclose(x, np.linalg.solve(L.T @ L + mu**2 * np.eye(6), L.T @ e), atol=1e-12)


def test_depth_modes(rng):
    s, Z, s_star, Z_star = _features(rng)
    L_cur = interaction_matrix(s.reshape(-1, 2), Z)
    L_des = interaction_matrix(s_star.reshape(-1, 2), Z_star)
    np.testing.assert_array_equal(estimated_interaction_matrix(s, Z, s_star, Z_star, DepthMode.CURRENT), L_cur)
    np.testing.assert_array_equal(estimated_interaction_matrix(s, Z, s_star, Z_star, "desired"), L_des)
    np.testing.assert_allclose(estimated_interaction_matrix(s, Z, s_star, Z_star, "mean"), 0.5 * (L_cur + L_des))
    with pytest.raises(ValueError, match="bogus"):
        estimated_interaction_matrix(s, Z, s_star, Z_star, "bogus")


def test_ibvs_twist_is_minus_gain_pinv_error(rng):
    s, Z, s_star, Z_star = _features(rng)
    twist, cond = ibvs_twist(s, Z, s_star, Z_star, gain=0.7)
    L = interaction_matrix(s.reshape(-1, 2), Z)
    np.testing.assert_allclose(twist, -0.7 * np.linalg.pinv(L) @ (s - s_star), atol=1e-12)
    assert cond == pytest.approx(np.linalg.cond(L))


def test_saturation_keeps_direction():
    twist = np.array([0.3, 0.4, 0.0, 0.0, 0.0, 2.0])  # |v| = 0.5, |w| = 2
    out = saturate_twist(twist, 0.25, 1.5)
    np.testing.assert_allclose(out, twist * 0.5)  # the linear bound binds
    out = saturate_twist(twist, 1.0, 1.0)
    np.testing.assert_allclose(out, twist * 0.5)  # the angular bound binds
    assert saturate_twist(twist, None, None) is twist
    np.testing.assert_array_equal(saturate_twist(twist, 10.0, 10.0), twist)


def test_saturation_differentiates_through_autodiff():
    """AutoDiffXd twists (Linearize) are scaled by the same factor as floats, and the factor's
    derivative is that of bound / |v|: compared with central finite differences of the float
    path, with the linear bound active, the angular one active, and neither."""
    from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff

    rng = np.random.default_rng(3)
    base = rng.normal(size=6)
    for bounds in ((0.25, None), (None, 0.3), (10.0, 10.0)):
        ad = saturate_twist(InitializeAutoDiff(base).ravel(), *bounds)
        assert isinstance(ad[0], AutoDiffXd)
        np.testing.assert_allclose(ExtractValue(ad).ravel(), saturate_twist(base, *bounds), rtol=1e-15)
        h = 1e-6
        fd = np.column_stack([(saturate_twist(base + h * e, *bounds) - saturate_twist(base - h * e, *bounds)) / (2 * h)
                              for e in np.eye(6)])
        np.testing.assert_allclose(ExtractGradient(ad), fd, atol=1e-8)
