"""Speed of the dot feature extractor and of Drake's VTK rendering.

Run:  python benchmarks/bench_feature_extractor.py [--frames 200] [--render-frames 40] [--json out.json]

Reports the median wall time per frame (one core) of:

* dot extraction on 640x480 synthetic images (5 anti-aliased dots of radius ~12 px moving a few
  pixels per frame, shading and noise): ``DotDetector.detect`` in tracking mode (windows
  around the previous centroids) on the Python path and compiled (kernels ``DotTracker``; the
  worst centroid difference between the two is printed), in full-frame mode (no previous
  frame), and one
  ``FeatureExtractor`` sample through Drake (forced unrestricted update + reading its outputs);
* rendering one colour frame with ``RgbdSensor`` + ``RenderEngineVtk`` at 640x480 and 320x240
  (the camera moves between frames so that every frame is rendered), and colour + depth.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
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
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import ImageRgba8U, RgbdSensor

from drake_vs.dots import DEFAULT_DOT_COLORS, DotDetector, draw_dots
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.rendering import render_camera_info
from drake_vs.systems.feature_extractor import FeatureExtractor

COLORS = DEFAULT_DOT_COLORS[:5]
BASE = np.array([[-120.3, -80.7], [95.55, -70.2], [10.1, 20.9], [-100.8, 110.35], [130.45, 90.6]])


def synthetic_frames(n, shape=(480, 640), radius=12.0, seed=0):
    rng = np.random.default_rng(seed)
    H, W = shape
    cc, rr = np.meshgrid(np.arange(W), np.arange(H))
    shade = 0.85 + 0.3 * (cc / W - 0.5) - 0.15 * (rr / H - 0.5)
    frames = []
    for k in range(n):
        angle = np.radians(0.5 * k)  # the pattern turns 0.5 deg per frame: ~1 px motion per dot
        c, s = np.cos(angle), np.sin(angle)
        centres = BASE @ np.array([[c, s], [-s, c]]) + [(W - 1) / 2, (H - 1) / 2]
        frames.append(draw_dots(shape, centres, radius, COLORS, shading=shade, noise_std=2.0, rng=rng))
    return frames


def median_ms(times):
    return 1e3 * float(np.median(times))


def bench_tracking(frames, compiled):
    """Per-frame wall times (s) of DotDetector.detect in tracking mode, and the detections."""
    detector = DotDetector(COLORS, compiled=compiled)
    assert detector.compiled == compiled, "the compiled kernels are not active"
    previous = detector.detect(frames[0])
    times, found = [], []
    for image in frames[1:]:
        start = time.perf_counter()
        previous = detector.detect(image, previous)
        times.append(time.perf_counter() - start)
        assert previous.valid.all(), previous.summary()
        found.append(previous)
    return times, found


def bench_extractor(frames):
    detector = DotDetector(COLORS)
    python_times, python_found = bench_tracking(frames, compiled=False)
    compiled_times, compiled_found = (bench_tracking(frames, compiled=True) if detector.compiled
                                      else ([float("nan")], python_found))
    worst = max(float(np.max(np.abs(a.centroids - b.centroids))) for a, b in zip(python_found, compiled_found))
    tracking, full = compiled_times if detector.compiled else python_times, []
    for image in frames[: max(30, len(frames) // 4)]:
        start = time.perf_counter()
        detector.detect(image)
        full.append(time.perf_counter() - start)
    K = CameraIntrinsics(fx=600.0, fy=600.0, cx=319.5, cy=239.5, width=640, height=480)
    fe = FeatureExtractor(COLORS, K, period=1 / 30)
    context = fe.CreateDefaultContext()
    images = [ImageRgba8U(640, 480) for _ in range(2)]
    for image, frame in zip(images, frames[:2]):
        image.mutable_data[:] = frame
    system = []
    for k in range(len(frames)):
        fe.GetInputPort("color_image").FixValue(context, images[k % 2])
        start = time.perf_counter()
        fe.ExecuteForcedEvents(context, publish=False)
        fe.GetOutputPort("features").Eval(context)
        fe.GetOutputPort("valid").Eval(context)
        system.append(time.perf_counter() - start)
    return {"tracking_ms": median_ms(tracking), "full_frame_ms": median_ms(full),
            "tracking_python_ms": median_ms(python_times), "tracking_compiled_ms": median_ms(compiled_times),
            "compiled_vs_python_worst_px": worst,
            "tracking_p90_ms": 1e3 * float(np.percentile(tracking, 90)), "leaf_system_sample_ms": median_ms(system)}


def build_render(width, height):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    world = plant.world_body()
    plant.RegisterVisualGeometry(world, RigidTransform([0, 0, -0.001]), Box(0.3, 0.3, 0.002), "plate",
                                 np.array([0.85, 0.85, 0.85, 1.0]))
    for i, ((x, y), color) in enumerate(zip(BASE / 1200.0, COLORS)):
        plant.RegisterVisualGeometry(world, RigidTransform([x, -y, 2.5e-5]), Cylinder(0.01, 5e-5), f"dot{i}",
                                     np.r_[color / 255.0, 1.0])
    camera = plant.AddRigidBody("camera", SpatialInertia.SolidSphereWithMass(0.1, 0.02))
    plant.Finalize()
    K = CameraIntrinsics(fx=600.0, fy=600.0, cx=319.5, cy=239.5, width=640, height=480).scaled(width / 640)
    core = RenderCameraCore("vtk", render_camera_info(K), ClippingRange(0.01, 10.0), RigidTransform())
    sensor = builder.AddSystem(RgbdSensor(plant.GetBodyFrameIdOrThrow(camera.index()), RigidTransform(),
                                          ColorRenderCamera(core, False),
                                          DepthRenderCamera(core, DepthRange(0.02, 5.0))))
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return builder.Build(), plant, camera, sensor


def bench_render(width, height, frames):
    diagram, plant, camera, sensor = build_render(width, height)
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    sensor_context = sensor.GetMyContextFromRoot(context)
    R = RotationMatrix.MakeXRotation(np.pi)  # looking down at the plate
    color, both = [], []
    for k in range(frames + 3):
        plant.SetFreeBodyPose(plant_context, camera, RigidTransform(R, [1e-4 * k, 0.0, 0.5]))
        start = time.perf_counter()
        sensor.color_image_output_port().Eval(sensor_context)
        if k >= 3:  # the first frames set VTK up
            color.append(time.perf_counter() - start)
    for k in range(frames):
        plant.SetFreeBodyPose(plant_context, camera, RigidTransform(R, [-1e-4 * k, 0.0, 0.5]))
        start = time.perf_counter()
        sensor.color_image_output_port().Eval(sensor_context)
        sensor.depth_image_32F_output_port().Eval(sensor_context)
        both.append(time.perf_counter() - start)
    return {"color_ms": median_ms(color), "color_and_depth_ms": median_ms(both)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200, help="synthetic frames for the extractor")
    parser.add_argument("--render-frames", type=int, default=40, help="rendered frames per size (>= 30)")
    parser.add_argument("--json", help="also write the numbers to this file")
    args = parser.parse_args(argv)
    extractor = bench_extractor(synthetic_frames(args.frames))
    render = {f"{w}x{h}": bench_render(w, h, max(args.render_frames, 30)) for w, h in ((640, 480), (320, 240))}
    rows = [
        ("track 5 dots in windows, 640x480, Python path", extractor["tracking_python_ms"]),
        ("track 5 dots in windows, 640x480, compiled", extractor["tracking_compiled_ms"]),
        ("extract 5 dots, tracking (windows), 640x480", extractor["tracking_ms"]),
        ("  (90th percentile)", extractor["tracking_p90_ms"]),
        ("extract 5 dots, full frame, 640x480", extractor["full_frame_ms"]),
        ("FeatureExtractor sample (LeafSystem, tracking)", extractor["leaf_system_sample_ms"]),
        ("VTK render colour 640x480", render["640x480"]["color_ms"]),
        ("VTK render colour + depth 640x480", render["640x480"]["color_and_depth_ms"]),
        ("VTK render colour 320x240", render["320x240"]["color_ms"]),
        ("VTK render colour + depth 320x240", render["320x240"]["color_and_depth_ms"]),
    ]
    print(f"{'median wall time per frame':50s} {'ms':>8s}")
    for name, value in rows:
        print(f"{name:50s} {value:8.3f}")
    print(f"compiled vs Python tracking: worst centroid difference {extractor['compiled_vs_python_worst_px']:.1e} px")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"extractor": extractor, "render": render}, f, indent=2)


if __name__ == "__main__":
    main()
