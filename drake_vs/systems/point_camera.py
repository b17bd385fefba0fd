"""PointCamera: ideal pinhole measurement of N target points.

.. pydrake_system::

    name: PointCamera
    input_ports:
    - camera_pose
    - target_pose
    output_ports:
    - features
    - pixels
    - depths
    - visible
    - measurement

Inputs: ``camera_pose`` (pose vector of the camera frame C in the world W) and
``target_pose`` (pose vector of the target frame O in W); pose vectors are
``[qw, qx, qy, qz, px, py, pz]``.  The target points ``p_OP`` (N x 3, metres, in O) and the
intrinsics are parameters.

Outputs (points in the order given, coordinates interleaved ``x0, y0, x1, y1, ...``):

* ``features``: normalized image coordinates (2N); with ``believed_intrinsics`` (a
  calibration error), the normalized coordinates a controller computes from the true pixels
  with the intrinsics it believes, ``K_believed^-1 K_true (x, y)``;
* ``pixels``: the same in pixels through K (2N);
* ``depths``: Z of each point in C (N, metres);
* ``visible``: 1.0 where the point is in front of the camera (Z > min_depth) and inside the
  image (with ``image_margin`` px to spare), else 0.0 (N);
* ``measurement``: features, depths and visible concatenated (4N), computed straight into the
  output by the compiled kernel: the free-camera loop splits it with a C++ ``Demultiplexer``
  (one Python callback a sample where the three outputs cost four).

A point at or behind the camera does not raise inside a simulation (that would lose the run):
it is projected as if at ``Z = min_depth`` and flagged not visible, and the run's monitor stops
with a verdict.  Use :func:`drake_vs.projection.project_points` for the raising variant.

The projection is computed once per context change, in a cache entry shared by the outputs.
The double-precision system computes it with the compiled kernel
(:func:`drake_vs.kernels.point_projector`) when ``compiled`` (the default) and the kernels are
active at construction; the Python path (AutoDiffXd, ``compiled=False``,
``DRAKE_VS_KERNELS=python``, :func:`drake_vs.kernels.python_only`) is the reference it agrees
with to 1e-12 (a few ulps: NumPy's BLAS product rounds differently).  A loop whose
error-controlled integrator sees the features (a continuous law) passes ``compiled=False``:
the step-size control turns last-bit differences into 1e-8 differences in the step times.
"""

from __future__ import annotations

import sys

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_vs import kernels
from drake_vs.intrinsics import CameraIntrinsics, pixel_maps
from drake_vs.projection import DEFAULT_MIN_DEPTH, project_points_unchecked
from drake_vs.se3 import POSE_VECTOR_SIZE, relative_rotation_and_position


@TemplateSystem.define("PointCamera_", T_list=[float, AutoDiffXd], scope=sys.modules[__name__])
def PointCamera_(T):
    class Impl(LeafSystem_[T]):
        """See the module docstring."""

        def _construct(self, p_OP, intrinsics: CameraIntrinsics, min_depth=DEFAULT_MIN_DEPTH,
                       image_margin=0.0, believed_intrinsics: CameraIntrinsics | None = None, compiled=True,
                       converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self.p_OP = np.array(p_OP, dtype=float)
            if self.p_OP.ndim != 2 or self.p_OP.shape[1] != 3 or self.p_OP.shape[0] < 1:
                raise ValueError(f"PointCamera: p_OP must be an N x 3 array of points, got shape {self.p_OP.shape}")
            self.intrinsics = intrinsics
            self.believed_intrinsics = believed_intrinsics
            self.min_depth = float(min_depth)
            self.image_margin = float(image_margin)
            n = self.num_points = self.p_OP.shape[0]
            self.camera_pose_input = self.DeclareVectorInputPort("camera_pose", POSE_VECTOR_SIZE)
            self.target_pose_input = self.DeclareVectorInputPort("target_pose", POSE_VECTOR_SIZE)
            self.compiled = bool(compiled)
            self._projector = None
            if T is float and self.compiled and kernels.active() is not None:
                self._projector = kernels.point_projector(self.p_OP, intrinsics, self.min_depth, self.image_margin,
                                                          believed_intrinsics)
            calc = self._calc_projection_kernel if self._projector is not None else self._calc_projection
            self._projection = self.DeclareCacheEntry(
                "projection", ValueProducer(allocate=lambda: Value[object](()), calc=calc),
                {self.input_port_ticket(self.camera_pose_input.get_index()),
                 self.input_port_ticket(self.target_pose_input.get_index())})
            deps = {self._projection.ticket()}
            self.features_output = self.DeclareVectorOutputPort(
                "features", 2 * n, lambda c, out: out.SetFromVector(self._projection.Eval(c)[0]), deps)
            self.pixels_output = self.DeclareVectorOutputPort("pixels", 2 * n, self._calc_pixels, deps)
            self.depths_output = self.DeclareVectorOutputPort(
                "depths", n, lambda c, out: out.SetFromVector(self._projection.Eval(c)[1]), deps)
            self.visible_output = self.DeclareVectorOutputPort(
                "visible", n, lambda c, out: out.SetFromVector(self._projection.Eval(c)[2]), deps)
            # The three together (features, depths, visible: 4N), for a loop that splits them with
            # a C++ Demultiplexer: one Python callback a sample instead of the cache and three.
            if self._projector is not None:
                self.measurement_output = self.DeclareVectorOutputPort(
                    "measurement", 4 * n, self._calc_measurement_kernel,
                    {self.input_port_ticket(self.camera_pose_input.get_index()),
                     self.input_port_ticket(self.target_pose_input.get_index())})
            else:
                self.measurement_output = self.DeclareVectorOutputPort(
                    "measurement", 4 * n, lambda c, out: out.SetFromVector(np.concatenate(self._projection.Eval(c))),
                    deps)
            maps = pixel_maps(intrinsics, self.image_margin, believed_intrinsics)
            self._K2_T, self._principal_point = maps.K2_T, maps.principal_point
            self._uv_centre, self._uv_inverse_half_size = maps.uv_centre, maps.uv_inverse_half_size
            self._calibration_A_T, self._calibration_b = maps.calibration_A_T, maps.calibration_b
            self._all_visible = np.ones(n)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.p_OP, other.intrinsics, other.min_depth, other.image_margin,
                            other.believed_intrinsics, other.compiled, converter=converter)

        def points_in_camera(self, context):
            """Positions p_CP (N x 3, metres) of the target points in the camera frame."""
            R_CO, p_CO = relative_rotation_and_position(
                self.camera_pose_input.Eval(context), self.target_pose_input.Eval(context))
            return self.p_OP @ R_CO.T + p_CO

        def _calc_projection(self, context, value):
            """Cache (features (2N,), depths (N,), visible (N,) as 0/1 floats)."""
            p_CP = self.points_in_camera(context)
            xy, Z, in_front = project_points_unchecked(p_CP, self.min_depth)
            xy_value = np.vectorize(lambda v: v.value())(xy) if xy.dtype == object else xy
            box = np.abs((xy_value @ self._K2_T + self._principal_point - self._uv_centre) * self._uv_inverse_half_size)
            if box.max() <= 1.0 and in_front.all():  # the common case, in four NumPy calls
                visible = self._all_visible
            else:
                visible = ((box <= 1.0).all(axis=1) & in_front).astype(float)
            if self.believed_intrinsics is not None:
                xy = xy @ self._calibration_A_T + self._calibration_b
            value.set_value((xy.reshape(-1), Z, visible))

        def _calc_projection_kernel(self, context, value):
            """The same cache value from the compiled kernel (float only).  The inputs are read as
            views of their values (``EvalBasicVector``: no copy), which the kernel only reads."""
            value.set_value(self._projector.project(self.camera_pose_input.EvalBasicVector(context).get_value(),
                                                    self.target_pose_input.EvalBasicVector(context).get_value()))

        def _calc_measurement_kernel(self, context, output):
            """The ``measurement`` output from the compiled kernel, written in place."""
            self._projector.project_into(self.camera_pose_input.EvalBasicVector(context).get_value(),
                                         self.target_pose_input.EvalBasicVector(context).get_value(),
                                         output.get_mutable_value())

        def _calc_pixels(self, context, output):
            """True pixels (the believed normalized features through the believed intrinsics)."""
            xy = self._projection.Eval(context)[0].reshape(-1, 2)
            K = self.believed_intrinsics or self.intrinsics
            output.SetFromVector((xy @ K.pixel_jacobian.T + np.array([K.cx, K.cy])).reshape(-1))

    return Impl


#: The double-precision PointCamera.
PointCamera = PointCamera_[None]
