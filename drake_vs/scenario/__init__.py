"""Scenario files: the typed schema (one module per section), loading with clear errors, and
the quantities derived from a scenario.

A scenario is YAML loaded by ``pydrake.common.yaml.yaml_load_typed`` into
:class:`Scenario`.  Errors name the file, the field (dotted path) and the value.  Sections:
:mod:`.camera`, :mod:`.target`, :mod:`.poses`, :mod:`.controller`, :mod:`.simulation`,
:mod:`.sensor`, :mod:`.robot`, :mod:`.demonstrations`, :mod:`.planning`; loading in :mod:`.loading`.  See ``docs/scenarios.md``.
"""

from drake_vs.scenario.camera import CameraConfig
from drake_vs.scenario.controller import ControllerConfig
from drake_vs.scenario.demonstrations import DemonstrationsConfig
from drake_vs.scenario.errors import ScenarioError, Where
from drake_vs.scenario.loading import (
    load_scenario,
    resolve_scenario_path,
    scenario_from_yaml,
    scenario_to_yaml,
    scenario_with,
    shipped_scenario_names,
    shipped_scenario_path,
)
from drake_vs.scenario.planning import PlanningSection, planning_config, planning_workcell, tracks
from drake_vs.scenario.poses import Geometry, PosesConfig, checked_transform
from drake_vs.scenario.robot import RobotConfig
from drake_vs.scenario.schema import (
    Scenario,
    believed_camera_mount,
    believed_intrinsics,
    derive_geometry,
    ibvs_parameters,
    make_intrinsics,
    servo_parameters,
    target_points,
)
from drake_vs.scenario.sensor import CalibrationErrorConfig, SensorConfig
from drake_vs.scenario.simulation import SimulationConfig
from drake_vs.scenario.target import TargetConfig

__all__ = [
    "CalibrationErrorConfig", "CameraConfig", "ControllerConfig", "DemonstrationsConfig", "Geometry",
    "PlanningSection", "PosesConfig", "RobotConfig", "Scenario", "ScenarioError", "SensorConfig", "SimulationConfig", "TargetConfig", "Where", "believed_camera_mount", "believed_intrinsics",
    "checked_transform", "derive_geometry", "ibvs_parameters", "load_scenario", "make_intrinsics", "planning_config",
    "planning_workcell",
    "resolve_scenario_path", "scenario_from_yaml", "scenario_to_yaml", "scenario_with", "servo_parameters",
    "shipped_scenario_names", "shipped_scenario_path", "target_points", "tracks",
]
