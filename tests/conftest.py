"""Shared helpers for the tests: an independent SE(3) exponential and random geometry."""

import numpy as np
import pytest
import scipy.linalg


def twist_matrix(twist):
    """4x4 se(3) matrix of a body twist [v; w] (independent of drake_vs.se3)."""
    v, w = np.asarray(twist[:3], float), np.asarray(twist[3:], float)
    M = np.zeros((4, 4))
    M[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
    M[:3, 3] = v
    return M


def expm_twist(twist, dt):
    """Homogeneous 4x4 pose increment exp(dt * twist^), by scipy's matrix exponential."""
    return scipy.linalg.expm(dt * twist_matrix(twist))


def homogeneous(R, p):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def autodiff_and_finite_difference_jacobians(system, inputs: dict, wrt: str, output, step: float = 1e-6,
                                             time: float = 0.0):
    """``(J_autodiff, J_central_difference)`` of ``output`` (an output port's name, or a function
    ``(system, context) -> vector``) with respect to input port ``wrt``, at the input values
    ``inputs`` (port name -> value) and ``time``, for a scalar-templated system: the AutoDiffXd
    copy's derivatives against central differences of the float system."""
    from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff

    evaluate = output if callable(output) else (lambda s, c: s.GetOutputPort(output).Eval(c))
    ad = system.ToAutoDiffXd()
    ad_context = ad.CreateDefaultContext()
    ad_context.SetTime(time)
    for name, value in inputs.items():
        value = np.asarray(value, dtype=float)
        ad.GetInputPort(name).FixValue(ad_context, InitializeAutoDiff(value).reshape(-1) if name == wrt else value)
    J_ad = ExtractGradient(np.asarray(evaluate(ad, ad_context)))

    context = system.CreateDefaultContext()
    context.SetTime(time)
    for name, value in inputs.items():
        system.GetInputPort(name).FixValue(context, np.asarray(value, dtype=float))
    x0 = np.asarray(inputs[wrt], dtype=float)
    columns = []
    for j in range(x0.size):
        values = []
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[j] += sign * step
            system.GetInputPort(wrt).FixValue(context, x)
            values.append(np.array(evaluate(system, context)))
        columns.append((values[0] - values[1]) / (2 * step))
    return J_ad, np.column_stack(columns)


def assert_png_drawn(path, size=None):
    """A PNG that decodes, has the expected ``(width, height)`` if given, and is not blank: many
    distinct colours, as a figure with curves and text has."""
    from PIL import Image

    with Image.open(path) as image:
        assert image.format == "PNG"
        if size is not None:
            assert image.size == tuple(size), image.size
        pixels = np.asarray(image.convert("RGB")).reshape(-1, 3)
    assert len(np.unique(pixels, axis=0)) > 20, f"{path} is (almost) uniform"
