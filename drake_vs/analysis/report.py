"""``drake-vs analyze``: the stability report of a scenario (stability.json, stability.md, plots)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_vs.analysis.arm import linearize_arm_loop
from drake_vs.analysis.linearization import (
    ContinuousLinearization,
    SampledLinearization,
    linearize_continuous_loop,
    linearize_sampled_loop,
)
from drake_vs.analysis.local import LocalConditions, local_conditions
from drake_vs.analysis.lyapunov import LyapunovCheck, lyapunov_along_run
from drake_vs.analysis.region import SweepResult, SweepSpec, plot_region, run_sweep
from drake_vs.loops import build_loop
from drake_vs.scenario import Scenario, ibvs_parameters
from drake_vs.simulation import SimulationResult, simulate
from drake_vs.strict_json import write_json


@dataclass
class StabilityReport:
    """Everything ``drake-vs analyze`` computes.  Kinematic scenarios fill ``continuous``,
    ``sampled`` (sampled law) and ``region``; arm scenarios fill ``arm``."""

    scenario: Scenario
    local: LocalConditions
    continuous: ContinuousLinearization | None
    sampled: SampledLinearization | None
    run: SimulationResult
    lyapunov: LyapunovCheck
    region: SweepResult | None
    arm: object | None = None
    #: What could not be analysed, and why: section name -> reason (also in the report).
    skipped: dict[str, str] = field(default_factory=dict)

    def to_json_dict(self) -> dict:
        out: dict = {
            "scenario": self.scenario.name,
            "depth_mode": self.local.depth_mode,
            "gain": self.scenario.controller.gain,
            "period": self.scenario.controller.period,
            "local": _local_json(self.local),
            "lyapunov": _lyapunov_json(self.lyapunov, self.run.summary),
        }
        if self.continuous is not None:
            out["continuous_linearization"] = _continuous_json(self.continuous)
        if self.arm is not None:
            out["arm_linearization"] = _arm_json(self.arm)
        if self.sampled is not None:
            out["sampled_linearization"] = _sampled_json(self.sampled)
        if self.region is not None:
            out["region_of_attraction"] = self.region.to_json_dict()
        out["not_analysed"] = dict(self.skipped)
        return out

    def markdown(self) -> str:
        lines = [
            f"# Stability of `{self.scenario.name}`",
            "",
            f"IBVS, depth mode `{self.local.depth_mode}`, gain lambda = {self.scenario.controller.gain:g} 1/s, "
            f"period T = {self.scenario.controller.period:g} s.",
            "",
        ]
        lines += _local_markdown(self.local)
        if self.skipped:
            lines += ["", "## Not analysed", ""]
            lines += [f"- {_SECTION_TITLES.get(name, name)}: {reason}" for name, reason in self.skipped.items()]
        if self.continuous is not None:
            lines += _continuous_markdown(self.continuous)
        if self.arm is not None:
            lines += _arm_markdown(self.arm)
        if self.sampled is not None:
            lines += _sampled_markdown(self.sampled)
        lines += _lyapunov_markdown(self.lyapunov, self.run.summary)
        if self.region is not None:
            lines += _region_markdown(self.region)
        return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ report sections


def _local_json(lc: LocalConditions) -> dict:
    return {
        "verdict": lc.verdict,
        "locally_stable": lc.locally_stable,
        "rank": lc.rank,
        "singular_values": lc.singular_values,
        "condition_number": lc.condition_number,
        "estimated_condition_number": lc.estimated_condition_number,
        "eig_Lhat_pinv_L": _complex(lc.eig_Lhat_pinv_L),
        "eig_L_Lhat_pinv": _complex(lc.eig_L_Lhat_pinv),
        "null_space_dimension": lc.null_space_dimension,
    }


def _local_markdown(lc: LocalConditions) -> list[str]:
    return [
        "## Local conditions at the goal",
        "",
        f"- {lc.verdict}.",
        f"- L* rank {lc.rank}, condition number {lc.condition_number:.3g}, singular values "
        f"{_fmt(lc.singular_values)}.",
        f"- eig(L_hat^+ L*) = {_fmt(lc.eig_Lhat_pinv_L)}",
        f"- eig(L* L_hat^+) = {_fmt(lc.eig_L_Lhat_pinv)} ({lc.null_space_dimension} zero: the dimensions of "
        "feature error the law cannot act on — room for local minima).",
        "",
    ]


def _lyapunov_json(ly: LyapunovCheck, run) -> dict:
    return {
        "kind": ly.kind,
        "decreasing_everywhere": ly.decreasing_everywhere,
        "increasing_intervals_s": ly.intervals,
        "max_relative_increase": ly.max_relative_increase,
        "run_verdict": run.verdict,
        "run_reason": run.reason,
    }


def _lyapunov_markdown(ly: LyapunovCheck, run) -> list[str]:
    return [
        "",
        "## Lyapunov function V = ||e||^2 / 2 along the scenario's run",
        "",
        f"- Run: {run.verdict} ({run.reason}).",
        f"- {ly.kind}: " + ("V decreases at every row." if ly.decreasing_everywhere else
                            f"V grows during {_intervals(ly.intervals)} (largest relative increase "
                            f"{ly.max_relative_increase:.3g})."),
    ]


def _continuous_json(c: ContinuousLinearization) -> dict:
    return {
        "stable": c.stable,
        "eigenvalues": _complex(c.eigenvalues),
        "eigenvalues_with_quaternion_norm_mode": _complex(c.eigenvalues_full),
        "quaternion_norm_eigenvalue": c.quaternion_norm_eigenvalue,
        "slowest_time_constant_s": c.slowest_time_constant,
        "max_abs_drake_minus_finite_difference": c.drake_vs_finite_difference,
        "max_abs_drake_minus_closed_form": c.drake_vs_closed_form,
        "closed_form": "-lambda L_hat^+ L* in camera body coordinates [dp_C; dtheta_C]",
    }


def _continuous_markdown(c: ContinuousLinearization) -> list[str]:
    return [
        "",
        "## Continuous closed loop linearized at the goal",
        "",
        f"- Eigenvalues (1/s): {_fmt(c.eigenvalues)}; {'stable' if c.stable else 'NOT stable'}; slowest time "
        f"constant {c.slowest_time_constant:.3g} s.",
        f"- Drake `Linearize` (AutoDiff) vs finite differences: max |difference| {c.drake_vs_finite_difference:.2e}; "
        f"vs the closed form -lambda L_hat^+ L*: {c.drake_vs_closed_form:.2e}.",
        f"- The 7-state Diagram also has the quaternion-norm mode at {c.quaternion_norm_eigenvalue:g} 1/s "
        "(the FreeCamera's renormalization, not a property of the loop).",
    ]


def _arm_json(a) -> dict:
    return {
        "kind": a.kind,
        "stable": a.stable,
        "equilibrium_q_deg": np.degrees(a.q_star),
        "eigenvalues": _complex(a.eigenvalues),
        "closed_form": None if a.closed_form is None else _complex(a.closed_form),
        "max_abs_drake_minus_finite_difference": a.max_abs_drake_minus_finite_difference,
        "slowest": [a.slowest.real, a.slowest.imag],
        "slowest_time_constant_s": a.time_constant,
        "states": a.state_names,
        "note": a.note,
    }


def _arm_markdown(a) -> list[str]:
    what = ("Drake `Linearize` of plant + camera + visual computed torque (continuous)"
            if a.kind == "continuous" else
            "one-frame map of plant + camera + IBVS + differential IK + computed torque (central differences)")
    lines = [
        "",
        "## Arm-level linearization at the goal",
        "",
        f"- {what}, at q* = {_fmt(np.degrees(a.q_star))} deg.",
        f"- Eigenvalues: {_fmt(a.eigenvalues)}; {'stable' if a.stable else 'NOT stable'}; slowest "
        f"{a.slowest:.5g}, time constant {a.time_constant:.3g} s.",
    ]
    if a.note:
        lines.append(f"- Note: {a.note}.")
    if a.closed_form is not None:
        lines.append(f"- Closed form (roots of s^2 + kd s + kp, six times): {_fmt(a.closed_form)}; Drake vs finite "
                     f"differences: max |difference| {a.max_abs_drake_minus_finite_difference:.2e}.")
    return lines


def _sampled_json(s: SampledLinearization) -> dict:
    return {
        "stable": s.stable,
        "eigenvalues": _complex(s.eigenvalues),
        "spectral_radius": s.spectral_radius,
        "gain_bound": s.gain_bound,
        "textbook_gain_bound": s.textbook_gain_bound,
        "gain_margin": s.gain_bound / s.gain,
        "contraction_time_constant_s": s.contraction_time_constant,
        "max_abs_simulated_minus_closed_form": s.simulated_vs_closed_form,
        "closed_form": "I - lambda T L_hat^+ L*",
    }


def _sampled_markdown(s: SampledLinearization) -> list[str]:
    return [
        "",
        f"## Sampled loop (T = {s.period:g} s, zero-order hold)",
        "",
        f"- One-period map eigenvalues: {_fmt(s.eigenvalues)}; spectral radius {s.spectral_radius:.6f} "
        f"({'stable' if s.stable else 'NOT stable'}); contraction time constant {s.contraction_time_constant:.3g} s.",
        f"- Largest stable gain {s.gain_bound:.4g} 1/s (margin x{s.gain_bound / s.gain:.3g}); textbook "
        f"bound lambda T < 2 gives {s.textbook_gain_bound:.4g} 1/s.",
        f"- Simulated one-period map vs closed form I - lambda T L_hat^+ L*: max |difference| "
        f"{s.simulated_vs_closed_form:.2e}.",
    ]


def _region_markdown(rg: SweepResult) -> list[str]:
    lines = ["", "## Region of attraction", "",
             f"{len(rg.records)} runs on {rg.processes} processes in {rg.wall_time:.1f} s "
             f"(seed {rg.spec.seed}).", "", "| depth mode | converged | classes |", "|---|---|---|"]
    for mode in rg.spec.depth_modes:
        counts = ", ".join(f"{k} {v}" for k, v in rg.counts(mode).items())
        lines.append(f"| {mode} | {100 * rg.fraction_converged(mode):.1f}% | {counts} |")
    return lines


_SECTION_TITLES = {
    "continuous_linearization": "continuous closed loop linearized at the goal",
    "sampled_linearization": "sampled loop's one-period map",
    "arm_linearization": "arm loop linearized at the goal",
    "region_of_attraction": "region of attraction",
}

#: Failures of one analysis step that the report states instead of raising: a linearization that
#: Drake cannot take, a singular matrix, an equilibrium that is not one.
_ANALYSIS_FAILURES = (RuntimeError, ValueError, ArithmeticError, np.linalg.LinAlgError)


def _attempt(skipped: dict[str, str], section: str, compute):
    """``compute()``, or None with the reason recorded in ``skipped[section]``."""
    try:
        return compute()
    except _ANALYSIS_FAILURES as error:
        skipped[section] = f"not computed: {type(error).__name__}: {error}"
        return None


def _rank_deficient_reason(local: LocalConditions) -> str | None:
    if local.rank >= 6:
        return None
    return (f"skipped: L* has rank {local.rank} < 6 at the goal (condition number {local.condition_number:.3g}), "
            "so the goal is not an isolated equilibrium of the closed loop (the pose is not observable from "
            "these features: collinear or coincident points?) and a linearization there says nothing")


def analyze(scenario: Scenario, sweep: SweepSpec | None = SweepSpec(), processes: int | None = None,
            progress=None) -> StabilityReport:
    """The stability report of a scenario (a sweep only for kinematic scenarios).  What cannot be
    analysed (a rank-deficient goal, a linearization that fails) is named in ``skipped`` with the
    reason, and the rest of the report is still computed."""
    params = ibvs_parameters(scenario)
    skipped: dict[str, str] = {}
    loop = build_loop(scenario)
    local = local_conditions(loop.desired_features, loop.desired_depths, params.gain, params.depth_mode,
                             params.constant_depth)
    deficient = _rank_deficient_reason(local)
    if scenario.robot is not None:
        run = simulate(scenario, loop=loop)
        arm = None
        if deficient:
            skipped["arm_linearization"] = deficient
        else:
            arm = _attempt(skipped, "arm_linearization", lambda: linearize_arm_loop(scenario))
        return StabilityReport(scenario, local, None, None, run, lyapunov_along_run(run.log, True), None,
                               arm=arm, skipped=skipped)
    continuous = sampled = None
    if deficient:
        skipped["continuous_linearization"] = deficient
        if params.sampled:
            skipped["sampled_linearization"] = deficient
    else:
        continuous = _attempt(skipped, "continuous_linearization", lambda: linearize_continuous_loop(scenario))
        if params.sampled:
            sampled = _attempt(skipped, "sampled_linearization", lambda: linearize_sampled_loop(scenario))
    run = simulate(scenario)
    lyapunov = lyapunov_along_run(run.log, params.sampled)
    region = None
    if sweep is not None:
        region = _attempt(skipped, "region_of_attraction",
                          lambda: run_sweep(scenario, sweep, processes=processes, progress=progress))
    return StabilityReport(scenario, local, continuous, sampled, run, lyapunov, region, skipped=skipped)


def write_report(report: StabilityReport, out: Path) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "stability.json", report.to_json_dict())
    (out / "stability.md").write_text(report.markdown())
    written = [out / "stability.json", out / "stability.md"]
    if _plot_eigenvalues(report, out / "eigenvalues.png"):
        written.append(out / "eigenvalues.png")
    _plot_lyapunov(report, out / "lyapunov.png")
    written.append(out / "lyapunov.png")
    if report.region is not None:
        plot_region(report.region, out / "region.png", title=f"{report.scenario.name}: region of attraction")
        written.append(out / "region.png")
    return written


def _plot_eigenvalues(report: StabilityReport, path: Path) -> bool:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    continuous = report.continuous.eigenvalues if report.continuous is not None else (
        report.arm.eigenvalues if report.arm is not None and report.arm.kind == "continuous" else None)
    discrete = report.sampled.eigenvalues if report.sampled is not None else (
        report.arm.eigenvalues if report.arm is not None and report.arm.kind == "one_frame_map" else None)
    panels = [p for p in (continuous, discrete) if p is not None]
    if not panels:  # nothing linearized (see the report's "Not analysed")
        return False
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4.5), squeeze=False)
    column = 0
    if continuous is not None:
        ax = axes[0][column]
        column += 1
        ax.scatter(continuous.real, continuous.imag, marker="x", s=60)
        ax.axvline(0, color="k", lw=0.8)
        ax.set_xlabel("Re (1/s)")
        ax.set_ylabel("Im (1/s)")
        ax.set_title("continuous closed loop" + (" (arm)" if report.arm is not None else " (camera tangent, 6)"))
        ax.grid(alpha=0.3)
    if discrete is not None:
        ax = axes[0][column]
        mu = discrete
        theta = np.linspace(0, 2 * np.pi, 200)
        ax.plot(np.cos(theta), np.sin(theta), "k-", lw=0.8)
        ax.scatter(mu.real, mu.imag, marker="x", s=60)
        ax.set_aspect("equal")
        ax.set_title(f"one-period map (T = {report.scenario.controller.period:.4g} s)")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def _plot_lyapunov(report: StabilityReport, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ly = report.lyapunov
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    a.semilogy(report.run.log.t, np.maximum(ly.V, 1e-300))
    a.set_ylabel("V = ||e||^2 / 2")
    a.grid(alpha=0.3)
    b.plot(ly.t, ly.rate, lw=1)
    if ly.increasing.any():
        b.plot(ly.t[ly.increasing], ly.rate[ly.increasing], "r.", ms=4, label="V grows")
        b.legend(fontsize=8)
    b.axhline(0, color="k", lw=0.8)
    b.set_ylabel(ly.kind)
    b.set_xlabel("t (s)")
    b.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _complex(values) -> list:
    return [[float(np.real(v)), float(np.imag(v))] for v in np.asarray(values)]


def _fmt(values) -> str:
    values = np.asarray(values)
    if np.iscomplexobj(values):
        return "[" + ", ".join(f"{v.real:.4g}" + (f"{v.imag:+.3g}j" if abs(v.imag) > 1e-9 else "") for v in values) + "]"
    return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"


def _intervals(intervals) -> str:
    shown = ", ".join(f"[{a:.2f}, {b:.2f}] s" for a, b in intervals[:5])
    return shown + (f" and {len(intervals) - 5} more intervals" if len(intervals) > 5 else "")

