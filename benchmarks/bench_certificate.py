"""Cost of a certified region of attraction (drake_vs.analysis.certificate) on tutorial4pts.

Run:  python benchmarks/bench_certificate.py [--repeat 3] [--samples 20000] [--modes current,desired,mean]
                                              [--solver clarabel] [--json out.json]
                                              [--sweep RANDOM --plot certified.png]

Per depth mode, the best of ``--repeat`` runs of each stage, on one core: the degree-3 Taylor
model (truncated power series), the SOS program's setup (Drake symbolic) and solve, and the
sampled check of the true loop (``--samples`` points, with the scenario's image).  Also prints
the certified sizes, so a change of speed can be told from a change of answer.

With ``--sweep RANDOM`` it also runs ``drake-vs analyze``'s sampled sweep (the default grid plus
RANDOM random starts, seed 0, the modes above, 1 process), prints how many starts lie inside each
certified set and whether they all converged, the fraction of the sweep's random box inside the
set (Monte Carlo, 100,000 draws), and with ``--plot`` draws the certified slices over the sweep
(docs/certificate_tutorial4pts.png is ``--sweep 100 --plot``).
"""

from __future__ import annotations

import argparse
import json
import time

from drake_vs import load_scenario
from drake_vs.analysis.certificate import agreement_with_sweep, certify_region
from drake_vs.analysis.error_dynamics import IbvsErrorDynamics
from drake_vs.scenario import derive_geometry, make_intrinsics, target_points

from _timing import pin_to_one_core


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--samples", type=int, default=20000)
    parser.add_argument("--modes", default="current,desired,mean")
    parser.add_argument("--solver", default="clarabel")
    parser.add_argument("--json", default=None)
    parser.add_argument("--sweep", type=int, default=None, help="also run the sampled sweep with this many random starts")
    parser.add_argument("--plot", default=None)
    args = parser.parse_args()
    pin_to_one_core()
    scenario = load_scenario("tutorial4pts")
    geometry = derive_geometry(scenario)
    p_OP, K, gain = target_points(scenario), make_intrinsics(scenario), scenario.controller.gain
    rows, certificates = [], []
    for mode in args.modes.split(","):
        best = {"taylor_s": float("inf"), "setup_s": float("inf"), "solve_s": float("inf"), "check_s": float("inf"),
                "total_s": float("inf")}
        for _ in range(args.repeat):
            start = time.perf_counter()
            IbvsErrorDynamics(p_OP, geometry.X_CO_desired, gain, mode).taylor_model(3)
            taylor = time.perf_counter() - start
            start = time.perf_counter()
            cert = certify_region(p_OP, geometry.X_CO_desired, gain, mode, intrinsics=K, samples=args.samples,
                                  solver=args.solver)
            total = time.perf_counter() - start
            for key, value in (("taylor_s", taylor), ("setup_s", cert.setup_time), ("solve_s", cert.solve_time),
                               ("check_s", cert.check_time), ("total_s", total)):
                best[key] = min(best[key], value)
        lo, hi = cert.depth_ratio_interval
        row = {"depth_mode": mode, "solver": cert.solver, **best, "samples": cert.samples, "rho_model": cert.rho_model,
               "rho": cert.rho, "shrunk_by": cert.shrunk_by, "max_roll_deg": cert.max_roll_deg,
               "depth_ratio_interval": [lo, hi]}
        rows.append(row)
        certificates.append(cert)
        print(f"{mode:8s} {cert.solver}: Taylor {1e3 * best['taylor_s']:.0f} ms, SOS setup {1e3 * best['setup_s']:.0f} ms, "
              f"solve {best['solve_s']:.2f} s, true-loop check ({cert.samples} samples) {best['check_s']:.2f} s, "
              f"certify_region {best['total_s']:.2f} s | roll <= {cert.max_roll_deg:.1f} deg, ratio [{lo:.3f}, {hi:.3f}]"
              + (f", shrunk: {cert.shrunk_by}" if cert.shrunk_by else ""))
    if args.sweep is not None:
        rows.append(against_sweep(scenario, geometry, certificates, args.sweep, args.plot))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)


def against_sweep(scenario, geometry, certificates, random_samples: int, plot) -> dict:
    import numpy as np

    from drake_vs.analysis.certificate_plot import plot_certified_region
    from drake_vs.analysis.region import SweepSpec, perturbed_X_CO, run_sweep

    modes = tuple(c.dynamics.depth_mode for c in certificates)
    spec = SweepSpec(random_samples=random_samples, seed=0, depth_modes=modes)
    result = run_sweep(scenario, spec, processes=1, progress=None)
    box = SweepSpec(rolls_deg=(), depth_ratios=(), random_samples=100_000, seed=1).perturbations()
    box_starts = [perturbed_X_CO(geometry.X_CO_desired, p) for p in box]
    out = {"sweep_runs": len(result.records), "modes": {}}
    for cert in certificates:
        mode = cert.dynamics.depth_mode
        records = [r for r in result.records if r.depth_mode == mode]
        agreement = agreement_with_sweep(cert, [perturbed_X_CO(geometry.X_CO_desired, r.perturbation) for r in records],
                                         [r.run_class for r in records])
        fraction = float(np.mean(cert.contains_X_CO(box_starts)))
        out["modes"][mode] = {**agreement.to_json_dict(), "sampled_fraction_converged": result.fraction_converged(mode),
                              "random_box_fraction_inside": fraction}
        print(f"{mode:8s} sweep: {agreement.inside} of {agreement.total} starts inside, {agreement.inside_converged} "
              f"converged ({'consistent' if agreement.consistent else 'NOT consistent: ' + str(agreement.inside_failed)}); "
              f"sampled region {100 * result.fraction_converged(mode):.0f}% converged; random box inside the set "
              f"{100 * fraction:.4f}%")
    if plot:
        plot_certified_region(certificates, plot, sweep=result, title=f"{scenario.name}: certified and sampled")
    return out


if __name__ == "__main__":
    main()
