"""``poses``: the initial and desired geometry, in either of its two forms.

* in the camera frame, as the seeds' and ViSP's ``cMo``: ``X_CO_initial`` and
  ``X_CO_desired`` (the world frame is then the target frame, ``X_WO = I``);
* in the world (seed section 7.2.2): ``X_WO``, ``X_WC_initial``, ``X_WC_desired``; the
  initial and desired ``X_CO`` follow as ``X_WC^-1 X_WO``.

Poses are ``pydrake.common.schema.Transform`` (``translation`` in metres plus
``rotation: !Rpy {deg: [r, p, y]}`` or ``!AngleAxis {angle_deg: a, axis: [x, y, z]}``).
"""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass

import numpy as np
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform

from drake_vs.projection import PointBehindCameraError, project_points, transform_points
from drake_vs.scenario.errors import Where
from drake_vs.scenario.ranges import Range

#: Poses within 10 km of the world origin.
TRANSLATION_RANGE = Range(-1e4, 1e4, unit="m")

CAMERA_FORM = ("X_CO_initial", "X_CO_desired")
WORLD_FORM = ("X_WO", "X_WC_initial", "X_WC_desired")


@dataclass
class PosesConfig:
    """Initial and desired geometry: either ``X_CO_*`` or ``X_WO`` with ``X_WC_*``."""

    X_CO_initial: Transform | None = None
    X_CO_desired: Transform | None = None
    X_WO: Transform | None = None
    X_WC_initial: Transform | None = None
    X_WC_desired: Transform | None = None

    def given(self) -> list[str]:
        return [name for name in CAMERA_FORM + WORLD_FORM if getattr(self, name) is not None]

    def geometry(self, where: Where) -> "Geometry":
        """World-frame poses from either form."""
        given = set(self.given())
        if given == set(CAMERA_FORM):
            return Geometry(
                X_WO=RigidTransform(),
                X_WC_initial=checked_transform(where.field("X_CO_initial"), self.X_CO_initial).inverse(),
                X_WC_desired=checked_transform(where.field("X_CO_desired"), self.X_CO_desired).inverse(),
            )
        if given == set(WORLD_FORM):
            return Geometry(*(checked_transform(where.field(name), getattr(self, name)) for name in WORLD_FORM))
        where.fail("give either X_CO_initial and X_CO_desired, or X_WO, X_WC_initial and X_WC_desired; got "
                   f"{self.given() or 'none'}")

    def validate(self, where: Where, p_OP: np.ndarray) -> None:
        """Both poses see every target point in front of the camera."""
        geometry = self.geometry(where)
        camera_form = self.X_CO_initial is not None
        for label, X_CO in (("initial", geometry.X_CO_initial), ("desired", geometry.X_CO_desired)):
            field_name = ("X_CO_" if camera_form else "X_WC_") + label
            check_points_in_front(where.field(field_name), X_CO, p_OP)


@dataclass(frozen=True)
class Geometry:
    """Initial and desired poses of a scenario, in the world W.

    ``X_WO`` target in world; ``X_WC_initial`` / ``X_WC_desired`` camera in world;
    ``X_CO_initial`` / ``X_CO_desired`` target in camera.
    """

    X_WO: RigidTransform
    X_WC_initial: RigidTransform
    X_WC_desired: RigidTransform

    @property
    def X_CO_initial(self) -> RigidTransform:
        return self.X_WC_initial.inverse() @ self.X_WO

    @property
    def X_CO_desired(self) -> RigidTransform:
        return self.X_WC_desired.inverse() @ self.X_WO


def checked_transform(where: Where, t: Transform) -> RigidTransform:
    """The RigidTransform of a scenario pose, or an error naming the field: a frame other
    than the world, a random pose, non-finite numbers or a matrix that is not a rotation."""
    if t.base_frame not in (None, "", "world"):
        where.field("base_frame").fail(f"only the world frame is supported, got '{t.base_frame}'")
    try:
        X = t.GetDeterministicValue()
    except Exception as exc:
        where.fail(f"not a deterministic pose: {exc}")
    if not np.all(np.isfinite(X.GetAsMatrix4())):
        where.fail(f"must be finite, got translation {X.translation()}")
    R = X.rotation().matrix()
    if not (np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0):
        where.field("rotation").fail("is not a rotation (zero-length axis?)")
    for i, value in enumerate(X.translation()):
        TRANSLATION_RANGE.check(Where(where.source, f"{where.path}.translation[{i}]"), float(value))
    return X


def check_points_in_front(where: Where, X_CO: RigidTransform, p_OP: np.ndarray, label: str = "target point") -> None:
    """Every point of the target projects (Z > 0 in the camera frame) at pose ``X_CO``."""
    try:
        project_points(transform_points(X_CO.rotation().matrix(), X_CO.translation(), p_OP), where=label)
    except PointBehindCameraError as exc:
        where.fail(f"{exc}")
