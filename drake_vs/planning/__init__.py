"""Planning from demonstrations (seed 001 section 6.4): demonstrations -> preprocessing ->
Kalman references -> one SOCP per step -> a plan a Puma 560 can execute eye-to-hand.
See docs/planning.md and docs/demonstrations.md.

    from drake_vs.planning import generate_demonstrations, simulation_1, make_plan, write_plan
    generated = generate_demonstrations(simulation_1())
    plan = make_plan(generated.demonstrations, workcell=generated.workcell)
    write_plan(plan, "results/plan_sim1")            # plan.csv, plan.json, plan.png
"""

from drake_vs._lazy import lazy_exports

# Imported on first use (PEP 562): a scenario's schema imports drake_vs.planning.synthetic,
# and a run that plans nothing should not pay for the planner, the SOCP and SciPy's spatial.
_EXPORTS = {
    "Demonstration": "drake_vs.planning.demonstrations",
    "DemonstrationFileError": "drake_vs.planning.demonstrations",
    "Plan": "drake_vs.planning.planner",
    "PlanFileError": "drake_vs.planning.plan_io",
    "PlanningConfig": "drake_vs.planning.config",
    "PlanningConfigError": "drake_vs.planning.config",
    "PlanningError": "drake_vs.planning.planner",
    "SmootherConfig": "drake_vs.planning.config",
    "SyntheticDemonstrationError": "drake_vs.planning.synthetic",
    "SyntheticDemonstrationsConfig": "drake_vs.planning.synthetic",
    "Workcell": "drake_vs.planning.workcell",
    "eye_to_hand_workcell": "drake_vs.planning.workcell",
    "feature_trajectory": "drake_vs.planning.trajectory",
    "gain_schedule": "drake_vs.planning.trajectory",
    "generate_demonstrations": "drake_vs.planning.synthetic",
    "load_plan": "drake_vs.planning.plan_io",
    "load_planning_config": "drake_vs.planning.config",
    "load_synthetic_config": "drake_vs.planning.synthetic",
    "make_plan": "drake_vs.planning.planner",
    "plan_trajectory_source": "drake_vs.planning.trajectory",
    "read_demonstrations": "drake_vs.planning.demonstrations",
    "simulation_1": "drake_vs.planning.synthetic",
    "simulation_2": "drake_vs.planning.synthetic",
    "validate_synthetic_config": "drake_vs.planning.synthetic",
    "write_demonstrations": "drake_vs.planning.demonstrations",
    "write_plan": "drake_vs.planning.plan_io",
}


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = [
    "Demonstration", "DemonstrationFileError", "Plan", "PlanFileError", "PlanningConfig", "PlanningConfigError",
    "PlanningError", "SmootherConfig", "SyntheticDemonstrationError", "SyntheticDemonstrationsConfig", "Workcell",
    "eye_to_hand_workcell", "feature_trajectory", "gain_schedule", "generate_demonstrations",
    "load_plan", "load_planning_config", "load_synthetic_config", "make_plan", "plan_trajectory_source",
    "read_demonstrations", "simulation_1", "simulation_2", "validate_synthetic_config", "write_demonstrations",
    "write_plan",
]
