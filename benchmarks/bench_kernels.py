"""Per-call cost of each compiled kernel (drake_vs.kernels) against the Python code it replaces.

Run:  python benchmarks/bench_kernels.py [--rounds 7] [--calls 20000] [--json out.json]

Inputs are those of one tutorial4pts sample (4 points, 8 x 6 interaction matrix).  Each pair
is timed interleaved (Python, kernel, Python, kernel, ...) on one core and the best round is
reported, in CPU time of this process (``time.process_time``: time spent descheduled on a
shared machine is not counted).  The Python side is what the systems call today: the
PointCamera's cache calc body, ``ibvs_twist``, ``se3_exp_pose_increment`` +
``compose_pose_with_increment``, ``pseudo_inverse_apply``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from drake_vs import kernels
from drake_vs.control_law import ibvs_twist, pseudo_inverse_apply
from drake_vs.interaction import interaction_matrix_from_features
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.projection import project_points_unchecked
from drake_vs.se3 import compose_pose_with_increment, relative_rotation_and_position, se3_exp_pose_increment

from _timing import pin_to_one_core


def per_call(fn, calls: int) -> float:
    start = time.process_time()
    for _ in range(calls):
        fn()
    return (time.process_time() - start) / calls


def python_projection(p_OP, K, pose_WC, pose_WO):
    """PointCamera_._calc_projection's numerics (float path), as written there."""
    K2_T = K.pixel_jacobian.T.copy()
    pp = np.array([K.cx, K.cy])
    low, high = -0.5, np.array([K.width - 0.5, K.height - 0.5])
    centre, inv_half = 0.5 * (high + low), 2.0 / (high - low)
    all_visible = np.ones(len(p_OP))

    def run():
        R_CO, p_CO = relative_rotation_and_position(pose_WC, pose_WO)
        p_CP = p_OP @ R_CO.T + p_CO
        xy, Z, in_front = project_points_unchecked(p_CP, 1e-6)
        box = np.abs((xy @ K2_T + pp - centre) * inv_half)
        visible = all_visible if box.max() <= 1.0 and in_front.all() else ((box <= 1.0).all(axis=1) & in_front).astype(float)
        return xy.reshape(-1), Z, visible

    return run


def cases():
    K = CameraIntrinsics(fx=800.0, fy=800.0, cx=319.5, cy=239.5, width=640, height=480)
    p_OP = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])
    pose_WO = np.array([1.0, 0, 0, 0, 0, 0, 0])
    pose_WC = np.array([0.95, 0.05, -0.05, 0.3, 0.1, -0.05, -0.9])
    pose_WC[:4] /= np.linalg.norm(pose_WC[:4])
    projector = kernels.point_projector(p_OP, K, 1e-6)
    s, Z, _ = projector.project(pose_WC, pose_WO)
    s_star = np.array([-0.1333, -0.1333, 0.1333, -0.1333, 0.1333, 0.1333, -0.1333, 0.1333])
    Z_star = np.full(4, 0.75)

    class P:  # IbvsParameters' attributes
        gain, depth_mode, pseudo_inverse, damping = 0.5, "current", "plain", 0.0
        max_linear_speed = max_angular_speed = constant_depth = None

    law = kernels.ibvs_law(4, P)
    L = interaction_matrix_from_features(s, Z)
    e = s - s_star
    twist = np.array([0.01, -0.02, 0.03, 0.1, -0.05, 0.2])
    held = np.concatenate([pose_WC, [1.0]])
    n = kernels.native

    def python_hold():
        q, p = se3_exp_pose_increment(twist, 0.04)
        return compose_pose_with_increment(held, q, p)

    return [
        ("PointCamera projection (4 points)", python_projection(p_OP, K, pose_WC, pose_WO),
         lambda: projector.project(pose_WC, pose_WO)),
        ("IBVS law: L, SVD pseudo-inverse, twist (4 points)", lambda: ibvs_twist(s, Z, s_star, Z_star, 0.5),
         lambda: law(s, Z, s_star, Z_star)),
        ("interaction matrix 8 x 6", lambda: interaction_matrix_from_features(s, Z),
         lambda: n.interaction_matrix(s, Z)),
        ("pseudo-inverse apply 8 x 6 (SVD + condition)", lambda: pseudo_inverse_apply(L, e),
         lambda: n.pseudo_inverse_apply(L, e, False, 0.0)),
        ("FreeCamera hold: exp(dt twist) and compose", python_hold, lambda: n.held_pose_at(held, twist, 1.04)),
        ("empty call into the extension (overhead floor)", lambda: None, lambda: n.last_jacobi_sweeps()),
    ]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--calls", type=int, default=20000)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    if kernels.active() is None:
        raise SystemExit("the compiled kernels are not active (not built, or DRAKE_VS_KERNELS=python)")
    pin_to_one_core()
    rows = []
    print(f"{'kernel':52s} {'Python us':>10s} {'kernel us':>10s} {'ratio':>7s}")
    for label, python_fn, kernel_fn in cases():
        best_py = best_c = float("inf")
        for _ in range(args.rounds):
            best_py = min(best_py, per_call(python_fn, args.calls))
            best_c = min(best_c, per_call(kernel_fn, args.calls))
        rows.append(dict(kernel=label, python_us=best_py * 1e6, kernel_us=best_c * 1e6))
        ratio = best_py / best_c if best_c > 0 else float("nan")
        print(f"{label:52s} {best_py * 1e6:10.2f} {best_c * 1e6:10.2f} {ratio:7.1f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)


if __name__ == "__main__":
    main()
