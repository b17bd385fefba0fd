"""Speed of the kinematic IBVS loop: wall time per simulated second and per controller sample.

Run:  python benchmarks/bench_kinematic.py [--repeat 5] [--json out.json]

Each case runs with the compiled kernels (when built) and on the pure-Python path
(``drake_vs.kernels.python_only``), interleaved.  Times only ``Simulator.AdvanceTo`` (not import, scenario loading or diagram build), as the
best of ``--repeat`` runs on one core.  Early stopping is disabled (stop tolerance 0) so
every run covers the full duration.  Also reports the fixed per-sample cost of the Drake
event machinery with trivial Python systems (same number of events and loggers), to show how
much of a sample is framework overhead and how much is the IBVS numerics.
"""

from __future__ import annotations

import argparse
import contextlib
import json

import _loop_shape

from drake_vs import load_scenario, scenario_with

from _timing import best_per_sample, best_run, pin_to_one_core


def time_run(scenario, repeat: int, python: bool = False) -> tuple[float, int]:
    """Best wall time and steps; ``python``: the systems built on the pure-Python path."""
    from drake_vs import kernels

    with kernels.python_only() if python else contextlib.nullcontext():
        best, steps, _ = best_run(scenario, scenario.simulation.duration, repeat)
    return best, steps


def framework_overhead(duration: float, period: float, repeat: int) -> float:
    """Seconds per sample of two periodic Python discrete updates, one Python output and four
    loggers doing no numerics: the floor under any pure-Python system of this shape."""
    from pydrake.systems.framework import DiagramBuilder, LeafSystem
    from pydrake.systems.primitives import LogVectorOutput

    class Held(LeafSystem):
        def __init__(self):
            super().__init__()
            self.u = self.DeclareVectorInputPort("u", 6)
            index = self.DeclareDiscreteState(6)
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self.update)
            self.DeclareStateOutputPort("y", index)

        def update(self, context, state):
            state.get_mutable_vector(0).SetFromVector(self.u.Eval(context))

    class Pass(LeafSystem):
        def __init__(self):
            super().__init__()
            self.u = self.DeclareVectorInputPort("u", 6)
            self.DeclareVectorOutputPort("y", 6, lambda c, o: o.SetFromVector(self.u.Eval(c)))

    builder = DiagramBuilder()
    a, b, p = builder.AddSystem(Held()), builder.AddSystem(Held()), builder.AddSystem(Pass())
    builder.Connect(a.get_output_port(), p.get_input_port())
    builder.Connect(p.get_output_port(), b.get_input_port())
    builder.Connect(b.get_output_port(), a.get_input_port())
    for port in (a.get_output_port(), b.get_output_port(), p.get_output_port(), p.get_output_port()):
        LogVectorOutput(port, builder, period)
    diagram = builder.Build()
    return best_per_sample(diagram, duration, period, repeat)


CASES = [
    # (label, scenario, overrides)
    ("tutorial4pts sampled 0.04 s, exact hold", "tutorial4pts", {}),
    ("tutorial4pts sampled 0.04 s, integrated camera (rk3 1e-6)", "tutorial4pts",
     {"simulation.camera_motion": "integrate"}),
    ("tutorial4pts continuous, rk3 accuracy 1e-6", "tutorial4pts", {"controller.period": 0.0}),
    ("tutorial4pts continuous, rk5 accuracy 1e-6", "tutorial4pts",
     {"controller.period": 0.0, "simulation.integrator.integration_scheme": "runge_kutta5"}),
    ("tutorial4pts continuous, radau3 accuracy 1e-6", "tutorial4pts",
     {"controller.period": 0.0, "simulation.integrator.integration_scheme": "radau3"}),
    ("rot90z sampled 0.04 s, exact hold", "rot90z", {}),
]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    pin_to_one_core()
    rows = []
    from drake_vs import kernels

    print(f"compiled kernels: {'active' if kernels.active() else 'NOT active (pure Python)'}")
    print(f"{'case':62s} {'wall ms':>8s} {'ms/sim s':>9s} {'us/sample':>10s} {'steps':>6s} {'python us/sample':>17s}")
    for label, name, overrides in CASES:
        s = scenario_with(load_scenario(name), **{"simulation.duration": args.duration,
                                                  "simulation.stop_tolerance": 0.0, **overrides})
        wall, steps = time_run(s, args.repeat)
        python_wall, _ = time_run(s, args.repeat, python=True)
        samples = round(args.duration / s.controller.period) + 1 if s.controller.period > 0 else None
        per_sample = wall / samples * 1e6 if samples else float("nan")
        python_per_sample = python_wall / samples * 1e6 if samples else float("nan")
        rows.append(dict(case=label, wall_s=wall, ms_per_simulated_s=wall / args.duration * 1e3,
                         us_per_sample=per_sample, steps=steps, python_wall_s=python_wall,
                         python_us_per_sample=python_per_sample))
        print(f"{label:62s} {wall * 1e3:8.1f} {wall / args.duration * 1e3:9.2f} {per_sample:10.1f} {steps:6d} "
              f"{python_per_sample:17.1f}")
    floor = framework_overhead(args.duration, 0.04, args.repeat)
    print(f"{'Drake event floor (2 periodic Python updates, 4 loggers)':62s} {'':8s} {'':9s} {floor * 1e6:10.1f}")
    shape = {crossings: _loop_shape.seconds_per_sample(args.duration, 0.04, args.repeat, crossings)
             for crossings in ("loop", "minimal")}
    print(f"{'the loop shape, no numerics, its crossings (_loop_shape.py)':62s} {'':8s} {'':9s} "
          f"{shape['loop'] * 1e6:10.1f}")
    print(f"{'the loop shape, no numerics, one read + one write a system':62s} {'':8s} {'':9s} "
          f"{shape['minimal'] * 1e6:10.1f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"cases": rows, "framework_floor_us_per_sample": floor * 1e6,
                       "loop_shape_us_per_sample": shape["loop"] * 1e6,
                       "loop_shape_minimal_us_per_sample": shape["minimal"] * 1e6}, f, indent=2)


if __name__ == "__main__":
    main()
