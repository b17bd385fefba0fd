"""FeatureExtractor: the LeafSystem on fixed synthetic images, then on Drake VTK renderings.

The rendering tests build a MultibodyPlant + SceneGraph scene with a light-grey plate carrying
coloured discs (thin cylinders), a RenderEngineVtk and an RgbdSensor whose CameraInfo comes
from a CameraIntrinsics, and compare the extracted centroids with the ideal pinhole image of
the discs (the centroid of the projected circle, an ellipse, computed by projecting its
boundary).  Findings they pin down (pydrake 1.58):

* RenderEngineVtk draws a point that CameraInfo's K projects to (u, v) centred on pixel
  (u - 0.5, v - 0.5): half a pixel up-left of CameraInfo's documented convention, which is
  also CameraIntrinsics' (pixel centres at integers).  ``render_camera_info`` compensates.
* The projected centre of a disc is not the centroid of its image; the difference is
  ``f (r/Z)^2 sin(t) cos(t) / (1 - (r/Z)^2 sin(t)^2)`` px for a disc of radius r at depth Z
  on the optical axis, tilted by t: 0.10 px for r = 1 cm, Z = 0.5 m, f = 600 px, t = 30 deg.
* VTK does not anti-alias: the discs are point-sampled, which leaves centroid errors of up to
  ~0.15 px (RMS ~0.05 px) at these sizes.
"""

import numpy as np
import pytest
from pydrake.common.value import Value
from pydrake.geometry import (
    Box,
    ClippingRange,
    ColorRenderCamera,
    Cylinder,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, Integrator
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U, RgbdSensor

from drake_vs.dots import DEFAULT_DOT_COLORS, DotDetections, DotImageError, draw_dots
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.projection import project_points
from drake_vs.rendering import VTK_PIXEL_OFFSET, render_camera_info
from drake_vs.systems.feature_extractor import FeatureExtractor

K = CameraIntrinsics(fx=600.0, fy=600.0, cx=319.5, cy=239.5, width=640, height=480)
COLORS = DEFAULT_DOT_COLORS[:5]
CENTRES = np.array([[200.3, 150.7], [420.55, 160.2], [330.1, 250.9], [210.8, 350.35], [440.45, 340.6]])


def rgba_image(array) -> ImageRgba8U:
    image = ImageRgba8U(array.shape[1], array.shape[0])
    image.mutable_data[:] = array
    return image


def synthetic(centres=CENTRES, radius=8.0, colors=COLORS, noise=1.0, seed=0) -> ImageRgba8U:
    return rgba_image(draw_dots((K.height, K.width), centres, radius, colors, noise_std=noise,
                                rng=np.random.default_rng(seed)))


def sample(system, context):
    """Run the extractor's sample on its own context (its forced unrestricted update, the same
    handler as the periodic event's)."""
    system.ExecuteForcedEvents(context, publish=False)


# --- The LeafSystem on its own -------------------------------------------------------------

def test_ports_by_name_and_sizes():
    fe = FeatureExtractor(COLORS, K, period=0.05)
    for name in ("color_image", "depth_image"):
        assert fe.GetInputPort(name) is not None
    sizes = {"pixels": 10, "features": 10, "valid": 5, "depths": 5}
    for name, size in sizes.items():
        assert fe.GetOutputPort(name).size() == size
    assert fe.GetOutputPort("detections") is not None
    # Outputs depend on the state only: no direct feedthrough from any input.
    for i in range(fe.num_input_ports()):
        for o in range(fe.num_output_ports()):
            assert not fe.HasDirectFeedthrough(i, o)


def test_sample_matches_ground_truth_and_features_are_normalized_pixels():
    fe = FeatureExtractor(COLORS, K, period=0.05)
    context = fe.CreateDefaultContext()
    fe.GetInputPort("color_image").FixValue(context, synthetic())
    assert (fe.GetOutputPort("valid").Eval(context) == 0).all()  # nothing sampled yet
    np.testing.assert_array_equal(fe.GetOutputPort("pixels").Eval(context).reshape(-1, 2), [[K.cx, K.cy]] * 5)
    sample(fe, context)
    pixels = fe.GetOutputPort("pixels").Eval(context)
    np.testing.assert_allclose(pixels.reshape(-1, 2), CENTRES, atol=0.05)
    np.testing.assert_allclose(fe.GetOutputPort("features").Eval(context),
                               K.pixel_to_normalized(pixels.reshape(-1, 2)).reshape(-1), rtol=0, atol=1e-15)
    assert (fe.GetOutputPort("valid").Eval(context) == 1.0).all()
    assert np.isnan(fe.GetOutputPort("depths").Eval(context)).all()  # no depth image connected
    detections = fe.GetOutputPort("detections").Eval(context)
    assert isinstance(detections, DotDetections) and detections.valid.all()


def test_outputs_are_held_between_samples_and_the_image_is_read_only_at_samples():
    class CountingImageSource(LeafSystem):
        """color_image output (time-dependent, so never cached across steps) counting its calcs."""

        def __init__(self):
            super().__init__()
            self.calls = 0
            self.images = [synthetic(), synthetic(CENTRES + [3.0, -2.0])]
            self.DeclareAbstractOutputPort("color_image", lambda: Value[ImageRgba8U](), self._calc,
                                           prerequisites_of_calc={self.time_ticket()})

        def _calc(self, context, output):
            self.calls += 1
            output.set_value(self.images[0] if context.get_time() < 0.15 else self.images[1])

    builder = DiagramBuilder()
    source = builder.AddSystem(CountingImageSource())
    fe = builder.AddSystem(FeatureExtractor(COLORS, K, period=0.1))
    builder.Connect(source.get_output_port(0), fe.GetInputPort("color_image"))
    # A continuous state elsewhere makes the integrator take many steps between samples.
    integrator = builder.AddSystem(Integrator(1))
    builder.Connect(builder.AddSystem(ConstantVectorSource([1.0])).get_output_port(), integrator.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_maximum_step_size(0.004)
    context = fe.GetMyContextFromRoot(simulator.get_mutable_context())
    simulator.Initialize()
    assert fe.held(context).time == 0.0  # sampled at initialization
    at_init = fe.GetOutputPort("pixels").Eval(context).copy()
    simulator.AdvanceTo(0.19)
    # Samples at 0, 0.1 (first image), the image switches at 0.15: still held.
    np.testing.assert_array_equal(fe.GetOutputPort("pixels").Eval(context), at_init)
    assert fe.held(context).time == pytest.approx(0.1)
    simulator.AdvanceTo(0.25)
    assert fe.held(context).time == pytest.approx(0.2)
    np.testing.assert_allclose(fe.GetOutputPort("pixels").Eval(context).reshape(-1, 2), CENTRES + [3.0, -2.0],
                               atol=0.05)
    assert simulator.get_num_steps_taken() > 50
    assert source.calls == 4  # initialization + samples at 0, 0.1, 0.2: never at integrator steps


def test_contexts_are_independent():
    fe = FeatureExtractor(COLORS, K, period=0.05)
    a, b = fe.CreateDefaultContext(), fe.CreateDefaultContext()
    fe.GetInputPort("color_image").FixValue(a, synthetic())
    fe.GetInputPort("color_image").FixValue(b, synthetic(CENTRES + 5.0))
    sample(fe, a)
    assert (fe.GetOutputPort("valid").Eval(b) == 0).all()
    sample(fe, b)
    np.testing.assert_allclose(fe.GetOutputPort("pixels").Eval(a).reshape(-1, 2), CENTRES, atol=0.05)
    np.testing.assert_allclose(fe.GetOutputPort("pixels").Eval(b).reshape(-1, 2), CENTRES + 5.0, atol=0.05)
    c = a.Clone()  # a clone carries the tracking state along
    np.testing.assert_array_equal(fe.GetOutputPort("pixels").Eval(c), fe.GetOutputPort("pixels").Eval(a))


def test_depth_image_gives_depths():
    fe = FeatureExtractor(COLORS, K, period=0.05)
    context = fe.CreateDefaultContext()
    fe.GetInputPort("color_image").FixValue(context, synthetic(CENTRES[:4], colors=COLORS[:4]))  # dot 4 missing
    depth = ImageDepth32F(K.width, K.height)
    cc, rr = np.meshgrid(np.arange(K.width), np.arange(K.height))
    depth.mutable_data[:, :, 0] = 0.4 + 1e-4 * cc + 1e-4 * rr
    fe.GetInputPort("depth_image").FixValue(context, depth)
    sample(fe, context)
    z = fe.GetOutputPort("depths").Eval(context)
    np.testing.assert_allclose(z[:4], 0.4 + 1e-4 * CENTRES[:4].sum(axis=1), atol=2e-4)
    assert np.isnan(z[4])
    assert fe.GetOutputPort("valid").Eval(context).tolist() == [1, 1, 1, 1, 0]


def test_lost_dot_is_invalid_and_its_pixels_are_held():
    fe = FeatureExtractor(COLORS, K, period=0.05)
    context = fe.CreateDefaultContext()
    fe.GetInputPort("color_image").FixValue(context, synthetic())
    sample(fe, context)
    before = fe.GetOutputPort("pixels").Eval(context).copy()
    moved = CENTRES + 1.0
    fe.GetInputPort("color_image").FixValue(context, synthetic(moved[[0, 1, 3, 4]], colors=COLORS[[0, 1, 3, 4]]))
    sample(fe, context)
    assert fe.GetOutputPort("valid").Eval(context).tolist() == [1, 1, 0, 1, 1]
    pixels = fe.GetOutputPort("pixels").Eval(context).reshape(-1, 2)
    np.testing.assert_array_equal(pixels[2], before.reshape(-1, 2)[2])  # held, finite
    np.testing.assert_allclose(pixels[[0, 1, 3, 4]], moved[[0, 1, 3, 4]], atol=0.05)
    assert "not found" in fe.GetOutputPort("detections").Eval(context).reasons[2]


def test_black_image_raises_naming_the_time():
    fe = FeatureExtractor(COLORS, K, period=0.1)
    simulator = Simulator(fe)
    context = simulator.get_mutable_context()
    fe.GetInputPort("color_image").FixValue(context, synthetic())
    simulator.Initialize()
    simulator.AdvanceTo(0.25)
    fe.GetInputPort("color_image").FixValue(context, ImageRgba8U(K.width, K.height))  # zeros: all black
    with pytest.raises(DotImageError, match=r"FeatureExtractor at t = 0\.3 s: color_image: image is all black"):
        simulator.AdvanceTo(0.5)


def test_wrong_image_size_and_bad_period_raise():
    fe = FeatureExtractor(COLORS, K, period=0.1)
    context = fe.CreateDefaultContext()
    fe.GetInputPort("color_image").FixValue(context, ImageRgba8U(320, 240))
    with pytest.raises(ValueError, match="color_image is 320 x 240 px but the intrinsics are for 640 x 480"):
        sample(fe, context)
    with pytest.raises(ValueError, match="period"):
        FeatureExtractor(COLORS, K, period=0.0)


def test_closed_loop_through_the_extractor_has_no_algebraic_loop():
    class DrawDots(LeafSystem):
        """Draws the dots 2 px right of where the extractor saw them (direct feedthrough)."""

        def __init__(self):
            super().__init__()
            self.pixels = self.DeclareVectorInputPort("pixels", 10)
            self.DeclareAbstractOutputPort("color_image", lambda: Value[ImageRgba8U](), self._calc)

        def _calc(self, context, output):
            uv = self.pixels.Eval(context).reshape(-1, 2)
            if not np.isfinite(uv).all() or np.allclose(uv, [K.cx, K.cy]):
                uv = CENTRES  # before the first sample: the initial pattern
            output.set_value(synthetic(uv + [2.0, 0.0], noise=0.0))

    builder = DiagramBuilder()
    fe = builder.AddSystem(FeatureExtractor(COLORS, K, period=0.1, sample_at_initialization=False))
    drawer = builder.AddSystem(DrawDots())
    builder.Connect(fe.GetOutputPort("pixels"), drawer.pixels)
    builder.Connect(drawer.get_output_port(0), fe.GetInputPort("color_image"))
    simulator = Simulator(builder.Build())  # Build() would throw on an algebraic loop
    simulator.AdvanceTo(0.35)  # samples at 0, 0.1, 0.2, 0.3: the dots walk 2 px right per sample
    context = fe.GetMyContextFromRoot(simulator.get_context())
    assert fe.GetOutputPort("valid").Eval(context).all()
    np.testing.assert_allclose(fe.GetOutputPort("pixels").Eval(context).reshape(-1, 2), CENTRES + [8.0, 0.0],
                               atol=0.05)


# --- With Drake's VTK renderer ---------------------------------------------------------------

DOT_RADIUS = 0.01      # m
DOT_THICKNESS = 5e-5   # m: thin, so the cylinder's side wall is negligible
DOTS_O = np.array([[0.052, 0.047], [-0.048, 0.055], [-0.057, -0.041], [0.046, -0.038], [0.004, -0.003],
                   [0.003, 0.072]])  # disc centres on the plate (m), irregular on purpose
RENDER_COLORS = DEFAULT_DOT_COLORS[:6]


def look_at(eye, target=(0.0, 0.0, 0.0), down=(0.0, -1.0, 0.0)) -> RigidTransform:
    """X_WC of a camera at ``eye`` whose z axis points at ``target``, y axis towards ``down``."""
    eye = np.asarray(eye, dtype=float)
    z = np.asarray(target, dtype=float) - eye
    z /= np.linalg.norm(z)
    y = np.asarray(down, dtype=float) - np.dot(down, z) * z
    y /= np.linalg.norm(y)
    return RigidTransform(RotationMatrix(np.column_stack([np.cross(y, z), y, z])), eye)


def build_render_scene(intrinsics, pixel_offset=VTK_PIXEL_OFFSET, gravity=False):
    """Plate (world-fixed, dots on its +z face at the world origin) and a free camera body."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    world = plant.world_body()
    plant.RegisterVisualGeometry(world, RigidTransform([0, 0, -0.001]), Box(0.3, 0.3, 0.002), "plate",
                                 np.array([0.85, 0.85, 0.85, 1.0]))
    for i, ((x, y), color) in enumerate(zip(DOTS_O, RENDER_COLORS)):
        plant.RegisterVisualGeometry(world, RigidTransform([x, y, DOT_THICKNESS / 2]),
                                     Cylinder(DOT_RADIUS, DOT_THICKNESS), f"dot{i}",
                                     np.r_[color / 255.0, 1.0])
    camera = plant.AddRigidBody("camera", SpatialInertia.SolidSphereWithMass(0.1, 0.02))
    if not gravity:
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()
    core = RenderCameraCore("vtk", render_camera_info(intrinsics, pixel_offset), ClippingRange(0.01, 10.0),
                            RigidTransform())
    sensor = builder.AddSystem(RgbdSensor(plant.GetBodyFrameIdOrThrow(camera.index()), RigidTransform(),
                                          ColorRenderCamera(core, False),
                                          DepthRenderCamera(core, DepthRange(0.02, 5.0))))
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    fe = builder.AddSystem(FeatureExtractor(RENDER_COLORS, intrinsics, period=0.1))
    builder.Connect(sensor.color_image_output_port(), fe.GetInputPort("color_image"))
    builder.Connect(sensor.depth_image_32F_output_port(), fe.GetInputPort("depth_image"))
    return builder.Build(), plant, camera, fe


def ideal_image(intrinsics, X_WC, n=2000):
    """(projected disc centres, centroids of the projected discs (ellipses), depths Z)."""
    X_CW = X_WC.inverse()
    R, p = X_CW.rotation().matrix(), X_CW.translation()
    centres_W = np.c_[DOTS_O, np.full(len(DOTS_O), DOT_THICKNESS)]  # top faces
    xy, Z = project_points(centres_W @ R.T + p)
    theta = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    circle = DOT_RADIUS * np.c_[np.cos(theta), np.sin(theta), np.zeros(n)]
    centroids = []
    for c in centres_W:
        q = (c + circle) @ R.T + p
        u, v = intrinsics.normalized_to_pixel(q[:, :2] / q[:, 2:]).T
        u1, v1 = np.roll(u, -1), np.roll(v, -1)
        cross = u * v1 - u1 * v
        area = cross.sum() / 2
        centroids.append([((u + u1) * cross).sum() / (6 * area), ((v + v1) * cross).sum() / (6 * area)])
    return intrinsics.normalized_to_pixel(xy), np.array(centroids), Z


def tilted(angle_deg, axis, distance=0.5):
    """Camera ``distance`` from the plate centre, its axis tilted by ``angle_deg`` from the normal."""
    t = np.radians(angle_deg)
    direction = {"x": [0.0, -np.sin(t), np.cos(t)], "y": [np.sin(t), 0.0, np.cos(t)],
                 "xy": [np.sin(t) / np.sqrt(2), -np.sin(t) / np.sqrt(2), np.cos(t)]}[axis]
    return look_at(distance * np.array(direction))


POSES = {
    "fronto-parallel": look_at([0.0, 0.0, 0.5]),
    "fronto-parallel, off-centre": look_at([0.02, -0.015, 0.45], target=(0.02, -0.015, 0.0)),
    "tilted 30 deg about x": tilted(30, "x"),
    "tilted 30 deg about y": tilted(30, "y"),
    "tilted 30 deg about the diagonal": tilted(30, "xy", distance=0.45),
}


@pytest.fixture(scope="module")
def render_scene():
    return build_render_scene(K)


def extract(scene, X_WC):
    diagram, plant, camera, fe = scene
    context = diagram.CreateDefaultContext()
    plant.SetFreeBodyPose(plant.GetMyContextFromRoot(context), camera, X_WC)
    diagram.ExecuteForcedEvents(context, publish=False)
    fc = fe.GetMyContextFromRoot(context)
    return (fe.GetOutputPort("pixels").Eval(fc).reshape(-1, 2), fe.GetOutputPort("valid").Eval(fc),
            fe.GetOutputPort("depths").Eval(fc), fe.GetOutputPort("detections").Eval(fc))


def rms(e):
    return float(np.sqrt((np.asarray(e) ** 2).sum(axis=1).mean()))


@pytest.mark.parametrize("pose", list(POSES))
def test_rendered_centroids_match_the_pinhole_image(render_scene, pose):
    X_WC = POSES[pose]
    uv, valid, depths, detections = extract(render_scene, X_WC)
    assert valid.all(), detections.summary()
    centres, centroids, Z = ideal_image(K, X_WC)
    error = rms(uv - centroids)
    print(f"\n{pose}: RMS {error:.3f} px vs the projected discs' centroids, {rms(uv - centres):.3f} px vs the "
          f"projected centres (perspective shift up to {np.abs(centroids - centres).max():.3f} px), "
          f"mean error {np.round((uv - centroids).mean(axis=0), 3)} px")
    assert error < 0.3  # requirement; measured 0.01-0.08 px
    assert np.abs(uv - centroids).max() < 0.3
    np.testing.assert_allclose(depths, Z, atol=1e-3)  # depth of the disc centres, to 1 mm


def test_drake_vtk_principal_point_is_half_a_pixel_off(render_scene):
    """With CameraInfo built from the intrinsics as they are (no compensation), every rendered
    disc is 0.5 px up-left of the pinhole image; with ``render_camera_info`` it is not."""
    raw = build_render_scene(K, pixel_offset=0.0)
    offsets_raw, offsets_fixed = [], []
    for X_WC in POSES.values():
        _, centroids, _ = ideal_image(K, X_WC)
        offsets_raw.append(extract(raw, X_WC)[0] - centroids)
        offsets_fixed.append(extract(render_scene, X_WC)[0] - centroids)
    mean_raw = np.concatenate(offsets_raw).mean(axis=0)
    mean_fixed = np.concatenate(offsets_fixed).mean(axis=0)
    print(f"\nmean (u, v) offset of rendered discs: {mean_raw.round(3)} px with CameraInfo(cx, cy), "
          f"{mean_fixed.round(3)} px with CameraInfo(cx + 0.5, cy + 0.5)")
    np.testing.assert_allclose(mean_raw, [-0.5, -0.5], atol=0.05)
    np.testing.assert_allclose(mean_fixed, [0.0, 0.0], atol=0.05)


def test_perspective_shift_of_a_disc_centroid_has_the_analytic_size():
    f, r, Z = 600.0, 0.01, 0.5
    intrinsics = CameraIntrinsics(fx=f, fy=f, cx=319.5, cy=239.5, width=640, height=480)
    for angle in (15.0, 30.0, 45.0, 60.0):
        X_WC = tilted(angle, "x", distance=Z)
        t = np.radians(angle)
        saved = DOTS_O.copy()
        try:
            DOTS_O[:] = 0.0  # every disc at the plate centre, on the optical axis
            centres, centroids, _ = ideal_image(intrinsics, X_WC)
        finally:
            DOTS_O[:] = saved
        shift = np.linalg.norm(centroids[0] - centres[0])
        Zc = Z - DOT_THICKNESS * np.cos(t)  # depth of the disc's top face centre
        expected = f * (r / Zc) ** 2 * np.sin(t) * np.cos(t) / (1 - (r / Zc) ** 2 * np.sin(t) ** 2)
        assert shift == pytest.approx(expected, rel=1e-3)
    assert 0.09 < f * (r / Z) ** 2 * np.sin(np.pi / 6) * np.cos(np.pi / 6) < 0.11  # 30 deg: ~0.1 px


def test_tracking_a_moving_camera_in_a_simulation(render_scene):
    """The camera drifts sideways at constant velocity (no gravity); the extractor samples at
    10 Hz inside the simulation and each held sample matches the image at its sample time."""
    diagram, plant, camera, fe = render_scene
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    X_WC0 = tilted(20, "y")
    velocity = np.array([0.04, 0.02, 0.0])  # m/s in W
    plant.SetFreeBodyPose(plant_context, camera, X_WC0)
    plant.SetFreeBodySpatialVelocity(plant_context, camera, SpatialVelocity(np.zeros(3), velocity))
    fc = fe.GetMyContextFromRoot(context)
    simulator.Initialize()
    errors = []
    for k in range(1, 4):
        simulator.AdvanceTo(0.1 * k + 0.01)
        held = fe.held(fc)
        assert held.time == pytest.approx(0.1 * k)
        assert held.valid.all(), held.detections.summary()
        assert not held.detections.searched_full_image.any()  # tracked in windows
        X_WC = RigidTransform(X_WC0.rotation(), X_WC0.translation() + velocity * held.time)
        errors.append(held.pixels.reshape(-1, 2) - ideal_image(K, X_WC)[1])
    assert rms(np.concatenate(errors)) < 0.3
