"""``planning``: the planner's parameters (:class:`~drake_vs.planning.PlanningConfig`, see
docs/planning.md), and the work cell a planning scenario describes.

A scenario plans when it has a ``demonstrations`` section (``planning`` is then optional: the
defaults).  It needs an eye-to-hand ``robot`` (a world-fixed camera at ``X_WC``, the object
held at ``X_EO``): the cell of seed 001 section 6.4.1.
"""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass

from drake_vs.arm_model import EYE_TO_HAND
from drake_vs.planning.config import PlanningConfig, PlanningConfigError, validate_config
from drake_vs.planning.workcell import Workcell
from drake_vs.scenario.errors import Where


@dataclass
class PlanningSection(PlanningConfig):
    """The ``planning`` section: :class:`~drake_vs.planning.PlanningConfig`'s fields, checked
    with the scenario's field names."""

    def validate(self, where: Where, num_points: int, image_size: tuple[int, int]) -> None:
        try:
            validate_config(self, num_points, image_size)
        except PlanningConfigError as error:
            where.field(error.field).fail(error.message)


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


def planning_workcell(scenario) -> Workcell:
    """The eye-to-hand cell of a scenario: the true camera's intrinsics, ``robot.X_WC`` and
    ``robot.X_EO``, ``robot.q_initial_deg`` (where configurations are solved from),
    ``robot.joint_limits_deg`` (or the model's) and ``target.points``."""
    check_planning_robot(scenario, "robot")
    robot = scenario.robot
    mount = robot.camera_mount(scenario.where("robot"))
    return Workcell(intrinsics=scenario.camera.intrinsics(scenario.where("camera")), X_WC=mount.X_parent_C,
                    X_EO=mount.X_parent_O, points_O=scenario.target.p_OP(), q_guess=robot.q_initial(),
                    joint_limits=robot.joint_limits())
