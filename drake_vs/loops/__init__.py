"""Built loops: one protocol (:class:`Loop`) for the free camera and the arms, and the
builders that wire a scenario into a Drake Diagram from small parts."""

from drake_vs.loops.free_camera_loop import build_free_camera_loop
from drake_vs.loops.parts import desired_measurement
from drake_vs.loops.protocol import Loop, ViewPorts
from drake_vs.scenario import Scenario


def build_arm_loop(scenario: Scenario, *args, **kwargs) -> Loop:
    """:func:`drake_vs.loops.arm_loop.build_arm_loop`, imported on first use (the arm's
    MultibodyPlant modules are not needed by a free-camera run: start-up time)."""
    from drake_vs.loops.arm_loop import build_arm_loop as build

    return build(scenario, *args, **kwargs)


def build_loop(scenario: Scenario, extend=None) -> Loop:
    """The diagram of a scenario: an arm loop when it has a ``robot`` section, else the
    free-camera kinematic loop.  ``extend(builder, ViewPorts)`` adds views before ``Build``."""
    if scenario.robot is not None:
        return build_arm_loop(scenario, extend=extend)
    return build_free_camera_loop(scenario, extend=extend)


__all__ = ["Loop", "ViewPorts", "build_arm_loop", "build_free_camera_loop", "build_loop", "desired_measurement"]
