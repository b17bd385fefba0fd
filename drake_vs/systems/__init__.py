"""Drake LeafSystems of drake_vs, one per module.

Each system declares named ports in its constructor and keeps the port handles as
attributes (``system.camera_twist_input`` ...); callers and tests use ports by name.
"""

from drake_vs.systems import _templates  # noqa: F401  (first: cheap template scopes, see there)
from drake_vs.systems.free_camera import FreeCamera, FreeCamera_
from drake_vs.systems.ibvs_controller import IbvsController, IbvsController_
from drake_vs.systems.point_camera import PointCamera, PointCamera_
from drake_vs.systems.run_judge import RunJudge, RunJudge_

__all__ = ["FreeCamera", "FreeCamera_", "IbvsController", "IbvsController_", "PointCamera", "PointCamera_",
           "RunJudge", "RunJudge_"]
