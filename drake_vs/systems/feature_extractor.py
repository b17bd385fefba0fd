"""FeatureExtractor: image features (dot centroids) from a rendered colour image, sampled.

.. pydrake_system::

    name: FeatureExtractor
    input_ports:
    - color_image
    - depth_image (optional)
    - model_depths (optional)
    output_ports:
    - pixels
    - features
    - valid
    - depths
    - detections
    - sample_time

The target carries N circular dots of distinct colours (see :mod:`drake_vs.dots`: a dot's
identity is its colour).  At each sample the extractor reads ``color_image``, detects / tracks
the dots and holds the result until the next sample, like a camera at 1/period frames per
second.  Rendering is expensive, so the image is read only at the samples (a periodic
unrestricted update), never at integrator steps.

Inputs:

* ``color_image``: ``ImageRgba8U``, what Drake's ``RgbdSensor`` outputs on ``color_image``
  (its size must be the intrinsics' ``width x height``);
* ``depth_image`` (optional): ``ImageDepth32F`` in metres, e.g. ``RgbdSensor``'s
  ``depth_image_32f``.  When connected, each valid dot's depth is the median of the valid depth
  pixels (finite, > 0) within 0.7 of its blob radius of its centroid.
* ``model_depths`` (optional, N, metres): depths known another way (a model of the target);
  used, sampled with the frame, when no depth image is connected.

Outputs (dots in the order of ``dot_colors``; coordinates interleaved ``u0, v0, u1, v1 ...``):

* ``pixels`` (2N): centroids in pixels, pixel (row r, column c) centred at ``u = c, v = r``
  (the convention of :mod:`drake_vs.intrinsics`);
* ``features`` (2N): the same in normalized image coordinates,
  ``intrinsics.pixel_to_normalized(pixels)``;
* ``valid`` (N): 1.0 for a dot measured at the last sample, 0.0 for one that was not (lost,
  ambiguous, at the border, merged; see :mod:`drake_vs.dots`);
* ``depths`` (N): metres, NaN where unknown (invalid dot, no valid depth pixel, or no
  ``depth_image`` connected);
* ``detections`` (abstract): the :class:`drake_vs.dots.DotDetections` of the last sample (with
  the reason why each invalid dot is invalid); before the first sample, every dot is invalid
  with the reason "not sampled yet".

An invalid dot's ``pixels`` and ``features`` hold its last valid measurement (the principal
point if it was never seen), so they stay finite in a closed loop; consumers must look at
``valid`` (``IbvsController`` has a ``feature_valid`` input for it).

All outputs are functions of the state only (``prerequisites_of_calc`` is the state), so a
loop closed through the extractor has no algebraic loop.  The tracking state (last detections,
held values) lives in the context's abstract state, so contexts and simulations are
independent.

Samples happen at ``offset + k * period`` and, by default, also at initialization, so outputs
are meaningful from t = 0.  An image that cannot come from a working camera (all black, empty, wrong size) raises
:class:`drake_vs.dots.DotImageError` naming the sample time; a uniform image that is not
black (the camera sees only background) makes every dot invalid with the reason "nothing in
view".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from drake_vs.dots import DotDetections, DotDetector, DotDetectorParams, DotImageError, UniformImageError, sample_depths
from drake_vs.intrinsics import CameraIntrinsics


@dataclass(frozen=True, eq=False)
class ExtractorSample:
    """What the extractor holds between samples (its abstract state; never mutated).

    Attributes:
        time: sample time (s), NaN before the first sample.
        detections: the dots of that sample (all invalid, "not sampled yet", before the first).
        pixels, features: (2N,) held values (see the module docstring).
        valid: (N,) 1.0 / 0.0.
        depths: (N,) metres, NaN where unknown.
    """

    time: float
    detections: DotDetections
    pixels: np.ndarray
    features: np.ndarray
    valid: np.ndarray
    depths: np.ndarray


def _frozen(a):
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


class FeatureExtractor(LeafSystem):
    """See the module docstring.

    Args:
        dot_colors: (N, 3) uint8 RGB colours of the dots, in feature order.
        intrinsics: the camera's intrinsics (image size and pixel -> normalized conversion).
        params: detector parameters (:class:`drake_vs.dots.DotDetectorParams`).
        period: sample period (s), > 0.
        offset: time of the first periodic sample (s).
        sample_at_initialization: also sample when the simulator initializes.
        depth_radius_fraction: fraction of a blob's radius within which depths are sampled.
        pixel_noise: standard deviation (px) of Gaussian noise added to each valid centroid
            at each sample (a noisy camera); reproducible from ``noise_seed`` and the sample
            index.
    """

    def __init__(self, dot_colors, intrinsics: CameraIntrinsics, params: DotDetectorParams | None = None,
                 period: float = 1.0 / 30.0, offset: float = 0.0, sample_at_initialization: bool = True,
                 depth_radius_fraction: float = 0.7, pixel_noise: float = 0.0, noise_seed: int = 0):
        super().__init__()
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"FeatureExtractor: period must be a positive number of seconds, got {period}")
        if not (np.isfinite(offset) and offset >= 0):
            raise ValueError(f"FeatureExtractor: offset must be >= 0 s, got {offset}")
        self.detector = DotDetector(dot_colors, params)
        self.params = self.detector.params
        self.dot_colors = self.detector.colors
        self.intrinsics = intrinsics
        self.period = float(period)
        self.offset = float(offset)
        self.depth_radius_fraction = float(depth_radius_fraction)
        if not (np.isfinite(pixel_noise) and pixel_noise >= 0):
            raise ValueError(f"FeatureExtractor: pixel_noise must be >= 0 px, got {pixel_noise}")
        self.pixel_noise = float(pixel_noise)
        self.noise_seed = int(noise_seed)
        n = self.num_dots = self.detector.num_dots

        self.color_image_input = self.DeclareAbstractInputPort("color_image", Value[ImageRgba8U]())
        self.depth_image_input = self.DeclareAbstractInputPort("depth_image", Value[ImageDepth32F]())
        self.model_depths_input = self.DeclareVectorInputPort("model_depths", n)

        self._state_index = self.DeclareAbstractState(Value[object](self.initial_sample()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.period, self.offset, self._sample)
        self.DeclareForcedUnrestrictedUpdateEvent(self._sample)
        if sample_at_initialization:
            self.DeclareInitializationUnrestrictedUpdateEvent(self._sample)

        deps = {self.all_state_ticket()}
        self.pixels_output = self.DeclareVectorOutputPort(
            "pixels", 2 * n, lambda c, out: out.SetFromVector(self.held(c).pixels), prerequisites_of_calc=deps)
        self.features_output = self.DeclareVectorOutputPort(
            "features", 2 * n, lambda c, out: out.SetFromVector(self.held(c).features), prerequisites_of_calc=deps)
        self.valid_output = self.DeclareVectorOutputPort(
            "valid", n, lambda c, out: out.SetFromVector(self.held(c).valid), prerequisites_of_calc=deps)
        self.depths_output = self.DeclareVectorOutputPort(
            "depths", n, lambda c, out: out.SetFromVector(self.held(c).depths), prerequisites_of_calc=deps)
        self.detections_output = self.DeclareAbstractOutputPort(
            "detections", lambda: Value[object](self.initial_sample().detections),
            lambda c, out: out.set_value(self.held(c).detections), prerequisites_of_calc=deps)
        self.sample_time_output = self.DeclareVectorOutputPort(
            "sample_time", 1, lambda c, out: out.SetAtIndex(0, self.held(c).time), prerequisites_of_calc=deps)

    def initial_sample(self) -> ExtractorSample:
        """The state before any sample: nothing valid, pixels at the principal point."""
        n = self.num_dots
        pixels = np.tile([self.intrinsics.cx, self.intrinsics.cy], n)
        nothing = DotDetections(centroids=_frozen(np.full((n, 2), np.nan)), areas=_frozen(np.full(n, np.nan)),
                                valid=np.zeros(n, dtype=bool), reasons=("not sampled yet",) * n,
                                searched_full_image=np.zeros(n, dtype=bool))
        return ExtractorSample(time=float("nan"), detections=nothing, pixels=_frozen(pixels),
                               features=_frozen(self._normalize(pixels)), valid=_frozen(np.zeros(n)),
                               depths=_frozen(np.full(n, np.nan)))

    def held(self, context) -> ExtractorSample:
        """The :class:`ExtractorSample` held in ``context`` (this system's context)."""
        return context.get_abstract_state(self._state_index).get_value()

    def _normalize(self, pixels):
        return self.intrinsics.pixel_to_normalized(np.reshape(pixels, (-1, 2))).reshape(-1)

    def _sample(self, context, state):
        state.get_mutable_abstract_state(self._state_index).set_value(self.measure(context))

    def measure(self, context) -> ExtractorSample:
        """The sample this system would take now (reads the image; does not change the state)."""
        t = context.get_time()
        image = self.color_image_input.Eval(context)
        data = image.data
        K = self.intrinsics
        if data.shape[1] != K.width or data.shape[0] != K.height:
            raise ValueError(f"FeatureExtractor at t = {t:.6g} s: color_image is {data.shape[1]} x {data.shape[0]} px "
                             f"but the intrinsics are for {K.width} x {K.height}")
        previous = self.held(context)
        try:
            detections = self.detector.detect(data, previous=previous.detections)
        except UniformImageError as error:
            # The camera sees only background: every dot is lost (a verdict, not a crash).
            n = self.num_dots
            detections = DotDetections(
                centroids=_frozen(np.full((n, 2), np.nan)), areas=_frozen(np.full(n, np.nan)),
                valid=np.zeros(n, dtype=bool), reasons=(f"nothing in view ({error})",) * n,
                searched_full_image=np.ones(n, dtype=bool))
        except DotImageError as error:
            raise DotImageError(f"FeatureExtractor at t = {t:.6g} s: color_image: {error}") from error
        valid = detections.valid
        measured = detections.centroids.reshape(-1)
        if self.pixel_noise > 0:
            index = max(0, int(round((t - self.offset) / self.period)))
            rng = np.random.default_rng([self.noise_seed, index])
            measured = measured + rng.normal(scale=self.pixel_noise, size=measured.shape)
        pixels = np.where(np.repeat(valid, 2), measured, previous.pixels)
        depths = np.full(self.num_dots, np.nan)
        if self.depth_image_input.HasValue(context):
            depth = self.depth_image_input.Eval(context).data
            if depth.shape[0] != K.height or depth.shape[1] != K.width:
                raise ValueError(f"FeatureExtractor at t = {t:.6g} s: depth_image is {depth.shape[1]} x "
                                 f"{depth.shape[0]} px but the intrinsics are for {K.width} x {K.height}")
            depths = sample_depths(depth, detections, self.depth_radius_fraction)
        elif self.model_depths_input.HasValue(context):  # known depths, sampled with the frame
            depths = np.where(valid, self.model_depths_input.Eval(context), np.nan)
        return ExtractorSample(
            time=t, detections=detections, pixels=_frozen(pixels), features=_frozen(self._normalize(pixels)),
            valid=_frozen(valid), depths=_frozen(depths))
