"""Planning a scenario: its demonstrations (files or synthetic), its work cell (camera and arm)
and its ``planning`` section give a :class:`~drake_vs.planning.Plan` (issue 10).

``drake-vs plan`` runs :func:`plan_scenario`; a tracking run plans on the fly the same way, or
loads the scenario's ``planning.plan_file`` (:func:`tracking_plan`).  Errors are the project's: a bad scenario raises
:class:`~drake_vs.scenario.ScenarioError` (file, dotted field, value), a bad demonstrations
file :class:`~drake_vs.planning.DemonstrationFileError` (file, row, column), a plan that
cannot be made :class:`~drake_vs.planning.PlanningError` (the step and the constraint groups).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_vs.planning import (
    Demonstration,
    DemonstrationFileError,
    Plan,
    PlanningError,
    SyntheticDemonstrationError,
    generate_demonstrations,
    make_plan,
    read_demonstrations,
)
from drake_vs.planning.plan_io import plan_report
from drake_vs.planning.synthetic import SyntheticDemonstrations
from drake_vs.planning.workcell import Workcell
from drake_vs.scenario import Scenario, ScenarioError, planning_config, planning_workcell


@dataclass(frozen=True)
class ScenarioPlan:
    """A plan and what it was made from.

    Attributes:
        scenario: the planning scenario.
        plan: the plan (its ``workcell`` is the scenario's).
        demonstrations: what it was planned from.
        generated: the generator's output (truth, joint paths) for synthetic demonstrations.
    """

    scenario: Scenario
    plan: Plan
    demonstrations: list[Demonstration]
    generated: SyntheticDemonstrations | None = None


def scenario_demonstrations(scenario: Scenario, workcell: Workcell | None = None
                            ) -> tuple[list[Demonstration], SyntheticDemonstrations | None]:
    """The demonstrations of a scenario's ``demonstrations`` section: read from its files, or
    generated in its work cell.  A frame the arm cannot reach is a ScenarioError naming the
    section, the demonstration and the frame."""
    section = scenario.demonstrations
    if section is None:
        scenario.where("demonstrations").fail(
            "this scenario has no demonstrations section: nothing to plan from (add one with files or synthetic, "
            "or plan a demonstrations CSV with --scenario)")
    if section.files:
        return read_demonstrations(*section.paths(scenario.source)), None
    cell = workcell if workcell is not None else planning_workcell(scenario)
    try:
        generated = generate_demonstrations(section.synthetic, cell)
    except SyntheticDemonstrationError as error:
        where = scenario.where("demonstrations.synthetic")
        (where.field(error.field) if error.field else where).fail(error.message)
    return generated.demonstrations, generated


def plan_scenario(scenario: Scenario, demonstrations: list[Demonstration] | None = None,
                  progress: Callable[[int, int], None] | None = None) -> ScenarioPlan:
    """Plan a scenario from its own demonstrations, or from ``demonstrations`` (e.g. a file
    given on the command line) in its work cell.  ``progress(done, total)`` follows the steps."""
    generated = None
    if demonstrations is None and scenario.demonstrations is None:
        scenario_demonstrations(scenario)          # the error: nothing to plan from
    cell = planning_workcell(scenario)
    if demonstrations is None:
        demonstrations, generated = scenario_demonstrations(scenario, cell)
    check_feature_count(scenario, demonstrations)
    plan = make_plan(demonstrations, planning_config(scenario), workcell=cell, progress=progress)
    return ScenarioPlan(scenario, plan, demonstrations, generated)


#: Plans made for tracking runs in this process, by the scenario's YAML text (a sweep or the
#: diagrams command builds the same loop many times; planning is deterministic).
_PLANS: dict[str, Plan] = {}


def tracking_plan(scenario: Scenario, progress: Callable[[int, int], None] | None = None) -> Plan:
    """The plan a tracking scenario executes: ``planning.plan_file`` loaded, or planned from
    the scenario's demonstrations (once per process for the same scenario text; ``progress``
    follows the steps).  A saved plan for another object is a ScenarioError naming
    ``planning.plan_file``; a plan that cannot be made one naming ``demonstrations``."""
    from drake_vs.planning.plan_io import PlanFileError, load_plan
    from drake_vs.planning.pose_estimation import PoseEstimationError
    from drake_vs.scenario import scenario_to_yaml

    config = planning_config(scenario)
    path = config.plan_path(scenario.source)
    if path is not None:
        where = scenario.where("planning.plan_file")
        try:
            plan = load_plan(path)
        except (PlanFileError, OSError, ValueError) as error:
            where.fail(str(error))
        if plan.num_points != len(scenario.target.points):
            where.fail(f"the plan at {path} has {plan.num_points} features, but target.points has "
                       f"{len(scenario.target.points)} points")
        if plan.workcell is None:
            plan = dataclasses.replace(plan, workcell=planning_workcell(scenario))
        return plan
    key = scenario_to_yaml(scenario) + f"\nsource: {scenario.source}"
    if key not in _PLANS:
        try:
            _PLANS[key] = plan_scenario(scenario, progress=progress).plan
        except (PlanningError, DemonstrationFileError, PoseEstimationError) as error:
            scenario.where("demonstrations").fail(f"the plan to track cannot be made: {error}")
    return _PLANS[key]


def check_feature_count(scenario: Scenario, demonstrations: list[Demonstration]) -> None:
    """The demonstrations' features are the target's points, in order."""
    n = len(scenario.target.points)
    for d in demonstrations:
        if d.num_points != n:
            raise ScenarioError(f"{d.source}: {d.num_points} features, but {scenario.source}: target.points has {n} "
                                f"points (the demonstrations' features must be the target's points, in order)")


def is_demonstrations_file(argument: str) -> bool:
    """A command-line argument that names a CSV file (a demonstrations file, not a scenario)."""
    path = Path(argument)
    return path.suffix.lower() == ".csv"


def demonstrations_scenario_error(argument: str) -> ScenarioError:
    """What ``drake-vs plan demos.csv`` without ``--scenario`` says."""
    return ScenarioError(
        f"{argument}: a demonstrations file holds the image paths, but planning also needs the camera "
        f"(intrinsics, X_WC) and the arm holding the object (X_EO, joint limits): give an eye-to-hand scenario "
        f"with --scenario, e.g. `drake-vs plan {argument} --scenario plan_sim1` (its target.points must be "
        f"the file's features, in order)")


def format_plan_summary(result: ScenarioPlan, name: str) -> str:
    """A few lines for the terminal: what was planned, the solver, the constraint checks."""
    plan, report = result.plan, plan_report(result.plan)
    frames = sorted({d.num_frames for d in result.demonstrations})
    span = f"{frames[0]}" if len(frames) == 1 else f"{frames[0]}-{frames[-1]}"
    timing, size = report["time"], report["problem_size"]
    status = report["status"] if isinstance(report["status"], str) else ", ".join(report["status"])
    violations = ", ".join(f"{g} {v['value']:.1e} {v['unit'].split(' ')[0]}"
                           for g, v in report["largest_violation"].items())
    active = ", ".join(f"{g} on {n}" for g, n in report["active_steps"].items()) or "none"
    slack = report["slack"]
    goal_px = float(np.linalg.norm(plan.features[-1] - plan.reference_features[-1], axis=1).max())
    goal_m = float(np.linalg.norm(plan.p_CO[-1] - plan.reference_p_CO[-1]))
    return "\n".join([
        f"plan       {name}: {len(result.demonstrations)} demonstrations of {span} frames, {plan.num_points} features",
        f"steps      {plan.num_steps} rows of {plan.period * 1e3:.1f} ms ({plan.duration:.3f} s), "
        f"{report['num_socps']} SOCPs ({size.get('variables')} variables, {size.get('lorentz_cones')} Lorentz cones)",
        f"solver     {report['solver']}: {status}; {timing['total_solve_s']:.3f} s in all, "
        f"{timing['per_step_mean_ms']:.2f} ms per step (max {timing['per_step_max_ms']:.2f})",
        f"violation  largest per group: {violations}",
        f"active     {active}; envelope slack {slack['image_envelope_max_px']:.3g} px "
        f"({slack['image_envelope_steps_used']} steps), {slack['cartesian_envelope_max_m']:.3g} m "
        f"({slack['cartesian_envelope_steps_used']} steps)",
        f"goal       plan ends {goal_px:.2f} px and {goal_m * 1e3:.2f} mm from the reference's end; "
        f"p_CO = {np.round(plan.p_CO[-1], 4).tolist()} m",
    ])
