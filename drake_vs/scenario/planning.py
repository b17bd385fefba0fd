"""``planning``: the planner's parameters (:class:`~drake_vs.planning.PlanningConfig`, see
docs/planning.md), and the work cell a planning scenario describes.

A scenario plans when it has a ``demonstrations`` section (``planning`` is then optional: the
defaults).  It needs an eye-to-hand ``robot`` (a world-fixed camera at ``X_WC``, the object
held at ``X_EO``): the cell of seed 001 section 6.4.1.
"""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass, field
from pathlib import Path

from drake_vs.camera_mount import EYE_TO_HAND
from drake_vs.planning.config import PlanningConfig, PlanningConfigError, validate_config
from drake_vs.scenario.demonstrations import scenario_folder
from drake_vs.scenario.errors import Where
from drake_vs.scenario.ranges import Range, check_ranges

#: What ``simulate`` does with a planning scenario: track the plan, track the raw Kalman reference
#: (seed Fig. 6.11: no optimization step), or regulate to ``poses.X_CO_desired`` (no tracking).
TRACKS = ("plan", "reference", "none")

#: The documented ranges of the execution fields (docs/scenarios.md).
RANGES = {
    "tracking_gains": Range(0.0, 2.0, low_open=True, high_open=True, unit="per control sample"),
    "tracking_switch_fraction": Range(0.0, 1.0, low_open=True, high_open=True),
}


@dataclass
class PlanningSection(PlanningConfig):
    """The ``planning`` section: :class:`~drake_vs.planning.PlanningConfig`'s fields, checked
    with the scenario's field names, and how ``simulate`` executes the plan (seed 001 section
    6.5; docs/planning.md, "Executing the plan").

    Attributes:
        track: ``plan`` (IBVS tracking of the plan with feed-forward), ``reference`` (of the raw
            Kalman reference, no optimization step) or ``none`` (regulation to
            ``poses.X_CO_desired``).
        plan_file: a saved plan (a ``drake-vs plan`` folder or its plan.csv, relative to the
            scenario file's folder) to track instead of planning when the run is built.
        tracking_gains: lambda per control sample before and after the switch (the seed's 0.75
            and 0.1); the law's gain is ``lambda / controller.period`` (1/s).
        tracking_switch_fraction: the fraction of the plan's duration after which the second
            gain applies (the seed's 4/5).
    """

    track: str = "plan"
    plan_file: str | None = None
    tracking_gains: list[float] = field(default_factory=lambda: [0.75, 0.1])
    tracking_switch_fraction: float = 0.8

    def plan_path(self, source: str) -> Path | None:
        """The saved plan's path (``source``: the scenario's file), or None (plan when built)."""
        if self.plan_file is None:
            return None
        path = Path(self.plan_file)
        return path if path.is_absolute() else scenario_folder(source) / path

    def validate(self, where: Where, num_points: int, image_size: tuple[int, int]) -> None:
        try:
            validate_config(self, num_points, image_size)
        except PlanningConfigError as error:
            where.field(error.field).fail(error.message)
        if self.track not in TRACKS:
            where.field("track").fail(f"'{self.track}' is not one of {', '.join(TRACKS)}")
        if len(self.tracking_gains) != 2:
            where.field("tracking_gains").fail(f"give 2 gains (before and after the switch), got {self.tracking_gains}")
        check_ranges(self, where, RANGES)
        path = self.plan_path(where.source)
        if path is not None and not (path.is_file() or (path / "plan.csv").is_file()):
            where.field("plan_file").fail(f"no plan at {path} (a drake-vs plan folder or its plan.csv; relative paths "
                                          "are taken from the scenario file's folder)")


def check_planning_robot(scenario, section: str) -> None:
    """A planning scenario's robot holds the object in front of a world-fixed camera."""
    robot = scenario.robot
    if robot is None:
        scenario.where(section).fail("planning needs a robot section with mount: eye_to_hand (a world-fixed "
                                     "camera, the object in the gripper)")
    if robot.mount != EYE_TO_HAND:
        scenario.where("robot.mount").fail(f"planning needs an eye_to_hand robot (a world-fixed camera, the object "
                                           f"in the gripper), got '{robot.mount}'")


def validate_planning_sections(scenario) -> None:
    """The ``demonstrations`` and ``planning`` sections and what they need of the others."""
    if scenario.demonstrations is None:
        if scenario.planning is not None:
            scenario.where("planning").fail("needs a demonstrations section (files or synthetic) to plan from")
        return
    check_planning_robot(scenario, "demonstrations")
    scenario.demonstrations.validate(scenario.where("demonstrations"))
    planning = scenario.planning if scenario.planning is not None else PlanningSection()
    planning.validate(scenario.where("planning"), len(scenario.target.points),
                      (scenario.camera.width, scenario.camera.height))


def planning_config(scenario) -> PlanningConfig:
    """The scenario's planning parameters (the defaults without a ``planning`` section)."""
    return scenario.planning if scenario.planning is not None else PlanningSection()


def planning_workcell(scenario) -> "Workcell":  # noqa: F821  (imported here: it builds an arm model)
    """The eye-to-hand cell of a scenario: the true camera's intrinsics, ``robot.X_WC`` and
    ``robot.X_EO``, ``robot.q_initial_deg`` (where configurations are solved from),
    ``robot.joint_limits_deg`` (or the model's) and ``target.points``."""
    from drake_vs.planning.workcell import Workcell

    check_planning_robot(scenario, "robot")
    robot = scenario.robot
    mount = robot.camera_mount(scenario.where("robot"))
    return Workcell(intrinsics=scenario.camera.intrinsics(scenario.where("camera")), X_WC=mount.X_parent_C,
                    X_EO=mount.X_parent_O, points_O=scenario.target.p_OP(), q_guess=robot.q_initial(),
                    joint_limits=robot.joint_limits())


def tracks(scenario) -> str:
    """What ``simulate`` does with a scenario: ``plan``, ``reference`` or ``none`` (a scenario
    without a ``demonstrations`` section regulates: ``none``)."""
    if scenario.demonstrations is None:
        return "none"
    return planning_config(scenario).track
