"""Planning from demonstrations (seed 001 section 6.4): demonstrations -> preprocessing ->
Kalman references -> one SOCP per step -> a plan a Puma 560 can execute eye-to-hand.
See docs/planning.md and docs/demonstrations.md.

    from drake_vs.planning import generate_demonstrations, simulation_1, make_plan, write_plan
    generated = generate_demonstrations(simulation_1())
    plan = make_plan(generated.demonstrations, workcell=generated.workcell)
    write_plan(plan, "results/plan_sim1")            # plan.csv, plan.json, plan.png
"""

from drake_vs.planning.config import PlanningConfig, PlanningConfigError, SmootherConfig, load_planning_config
from drake_vs.planning.demonstrations import (
    Demonstration,
    DemonstrationFileError,
    read_demonstrations,
    write_demonstrations,
)
from drake_vs.planning.plan_io import PlanFileError, load_plan, write_plan
from drake_vs.planning.planner import Plan, PlanningError, make_plan
from drake_vs.planning.synthetic import (
    SyntheticDemonstrationError,
    SyntheticDemonstrationsConfig,
    generate_demonstrations,
    load_synthetic_config,
    simulation_1,
    simulation_2,
    validate_synthetic_config,
)
from drake_vs.planning.trajectory import feature_trajectory, gain_schedule, plan_trajectory_source
from drake_vs.planning.workcell import Workcell, eye_to_hand_workcell

__all__ = [
    "Demonstration", "DemonstrationFileError", "Plan", "PlanFileError", "PlanningConfig", "PlanningConfigError",
    "PlanningError", "SmootherConfig", "SyntheticDemonstrationError", "SyntheticDemonstrationsConfig", "Workcell",
    "eye_to_hand_workcell", "feature_trajectory", "gain_schedule", "generate_demonstrations",
    "load_plan", "load_planning_config", "load_synthetic_config", "make_plan", "plan_trajectory_source",
    "read_demonstrations", "simulation_1", "simulation_2", "validate_synthetic_config", "write_demonstrations",
    "write_plan",
]
