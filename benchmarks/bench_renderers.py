"""RenderEngineVtk against RenderEngineGl on the default demo (puma_rendered, 640x480).

Run:  xvfb-run -a python benchmarks/bench_renderers.py [--frames 60] [--repeat 3]
          [--run-duration 3] [--demo-duration 0] [--json out.json]

pydrake 1.58's RenderEngineGl opens an X display (GLX; it has no EGL backend), so GL needs
Xvfb (``apt-get install xvfb``); without a display only VTK is measured.  Everything is built
with drake_vs's own code: the puma_rendered loop (``build_loop``, ``sensor.renderer`` set to
each engine), its RgbdSensor, and the DotDetector the FeatureExtractor runs.  Each engine is
measured in its own process (the two clash in one process under X), on one core.

Reports, for each renderer:

* per-frame wall time of one colour render and of colour + depth (the demo renders both), the
  arm moved between frames so every frame is rendered anew (median over ``--frames`` frames,
  best of ``--repeat`` fresh diagrams);
* the dot centroids (tracking, as the extractor does) of every frame of a ``--run-duration``
  closed-loop VTK run, re-rendered by each engine at the logged joint angles: the largest
  centroid difference between VTK and GL, and each engine's largest difference from the ideal
  projection (PointCamera pixels);
* the closed loop run with each engine: the largest difference of the logged pixels (the
  feedback carries any rendering difference into the trajectory);
* with ``--demo-duration D > 0``, ``simulate`` of puma_rendered for D s (early stop disabled):
  the real-time factor (simulated / wall) with each engine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from drake_vs import load_scenario, scenario_with
from drake_vs.dots import DotDetector
from drake_vs.loops import build_loop
from drake_vs.rendering import RENDERERS, RendererUnavailable
from drake_vs.simulation import simulate

from _timing import best_run, pin_to_one_core


def demo_scenario(renderer: str, **changes):
    return scenario_with(load_scenario("puma_rendered"), **{"sensor.renderer": renderer, **changes})


class Camera:
    """The demo's rendered camera in a default context: render at joint angles ``q``."""

    def __init__(self, renderer: str):
        self.loop = build_loop(demo_scenario(renderer))
        self.context = self.loop.diagram.CreateDefaultContext()
        self.plant, self.sensor = self.loop.robot.plant, self.loop.rendered.sensor
        self.sensor_context = self.sensor.GetMyContextFromRoot(self.context)
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        camera = self.loop.point_camera
        self.ideal_port, self.ideal_context = camera.pixels_output, camera.GetMyContextFromRoot(self.context)
        self.detector = DotDetector(self.loop.rendered.extractor.dot_colors)

    def set_q(self, q) -> None:
        self.plant.SetPositions(self.plant_context, self.loop.robot.model_instance, np.asarray(q, dtype=float))

    def color(self) -> np.ndarray:
        return self.sensor.color_image_output_port().Eval(self.sensor_context).data

    def depth(self) -> np.ndarray:
        return self.sensor.depth_image_32F_output_port().Eval(self.sensor_context).data

    def ideal_pixels(self) -> np.ndarray:
        return np.asarray(self.ideal_port.Eval(self.ideal_context)).reshape(-1, 2)


def path_q(q0, frames: int) -> list[np.ndarray]:
    """Joint angles moving a little each frame (every frame differs; the dots stay in view)."""
    return [q0 + 0.002 * k * np.array([1.0, -0.5, 0.7, 1.0, -0.8, 0.6]) for k in range(frames)]


def render_cost(renderer: str, frames: int, repeat: int) -> dict:
    """Best-of-``repeat`` median ms per frame: colour alone, colour + depth."""
    best = {"color_ms": float("inf"), "color_depth_ms": float("inf")}
    for _ in range(repeat):
        camera = Camera(renderer)
        qs = path_q(camera.loop.robot.q_initial, frames + 1)
        camera.set_q(qs[0])
        camera.color(), camera.depth()  # first frame: engine set-up
        for key, depth in (("color_ms", False), ("color_depth_ms", True)):
            times = []
            for q in qs[1:]:
                camera.set_q(q + (0.0005 if depth else 0.0))  # not the poses just rendered
                start = time.perf_counter()
                camera.color()
                if depth:
                    camera.depth()
                times.append(time.perf_counter() - start)
            best[key] = min(best[key], 1e3 * float(np.median(times)))
    return best


def centroids_along(renderer: str, qs) -> tuple[np.ndarray, np.ndarray]:
    """(K, N, 2) tracked centroids rendered by ``renderer`` at each q, and the ideal pixels."""
    camera = Camera(renderer)
    found, ideal, previous = [], [], None
    for q in qs:
        camera.set_q(q)
        previous = camera.detector.detect(camera.color(), previous)
        found.append(previous.centroids)
        ideal.append(camera.ideal_pixels())
    return np.array(found), np.array(ideal)


def max_abs(a) -> float:
    a = np.abs(np.asarray(a, dtype=float))
    return float(np.nanmax(a)) if np.isfinite(a).any() else float("nan")


def measure_dots(renderer: str, run_duration: float, qs=None) -> dict:
    """The closed loop with ``renderer`` for ``run_duration`` (its joint angles and logged
    pixels), and the centroids ``renderer`` gives at the joint angles ``qs`` (default: its own
    run's, one per frame)."""
    run = simulate(demo_scenario(renderer, **{"simulation.duration": run_duration}))
    log = run.log
    n = run.loop.robot.arm.num_joints
    run_qs = np.column_stack([log.extra_columns[f"q{j}"] for j in range(n)])
    qs = run_qs if qs is None else qs
    centroids, ideal = centroids_along(renderer, qs)
    return {"run_qs": run_qs, "run_pixels": log.pixels, "centroids": centroids, "ideal": ideal}


def compare_dots(dots: dict) -> dict:
    """VTK's and GL's centroids at the joint angles of every frame of the VTK run, and the
    closed loops' logged pixels."""
    vtk = dots["vtk"]
    out = {"frames": len(vtk["centroids"])}
    for r, d in dots.items():
        out[f"{r}_vs_ideal_px"] = max_abs(d["centroids"] - d["ideal"])
        out[f"{r}_mean_vs_ideal_px"] = float(np.nanmean(np.abs(d["centroids"] - d["ideal"])))
    # The harness reproduces the run's own measurements (VTK is deterministic).
    out["vtk_rerender_vs_run_log_px"] = max_abs(vtk["centroids"].reshape(out["frames"], -1) - vtk["run_pixels"])
    if "gl" in dots:
        gl = dots["gl"]
        diff = gl["centroids"] - vtk["centroids"]
        out["gl_vs_vtk_px"] = max_abs(diff)
        out["gl_vs_vtk_mean_px"] = float(np.nanmean(np.abs(diff)))
        out["frames_gl_vs_vtk_over_0.05px"] = int((np.nanmax(np.abs(diff), axis=(1, 2)) > 0.05).sum())
        k = min(len(gl["run_pixels"]), len(vtk["run_pixels"]))
        out["closed_loop_pixels_gl_vs_vtk_px"] = max_abs(gl["run_pixels"][:k] - vtk["run_pixels"][:k])
        out["closed_loop_joints_gl_vs_vtk_rad"] = max_abs(gl["run_qs"][:k] - vtk["run_qs"][:k])
    return out


def demo_rtf(renderer: str, duration: float, repeat: int) -> dict:
    scenario = demo_scenario(renderer, **{"simulation.duration": duration, "simulation.stop_tolerance": 0.0})
    wall, steps, _ = best_run(scenario, duration, repeat)
    return {"wall_s": wall, "simulated_s": duration, "realtime_factor": duration / wall}


def worker(args) -> None:
    """One renderer in this process (RenderEngineGl and RenderEngineVtk in one process under
    X clash: GLX BadAccess or eglMakeCurrent failures), results to ``args.out`` (npz)."""
    pin_to_one_core()
    r = args.worker
    try:
        build_loop(demo_scenario(r))
    except RendererUnavailable as error:
        print(f"{r}: unavailable: {error}", file=sys.stderr)
        sys.exit(3)
    cost = render_cost(r, args.frames, args.repeat)
    qs = np.load(args.qs) if args.qs else None
    dots = measure_dots(r, args.run_duration, qs)
    demo = demo_rtf(r, args.demo_duration, max(1, args.repeat - 1)) if args.demo_duration > 0 else {}
    np.savez(args.out, cost=json.dumps(cost), demo=json.dumps(demo), **dots)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--run-duration", type=float, default=3.0)
    parser.add_argument("--demo-duration", type=float, default=0.0)
    parser.add_argument("--json", default=None)
    parser.add_argument("--worker", choices=RENDERERS, help=argparse.SUPPRESS)
    parser.add_argument("--qs", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        return worker(args)
    print(f"DISPLAY={os.environ.get('DISPLAY', '')!r}")
    report = {"renderers": [], "cost": {}, "demo": {}}
    dots = {}
    common = ["--frames", str(args.frames), "--repeat", str(args.repeat), "--run-duration", str(args.run_duration),
              "--demo-duration", str(args.demo_duration)]
    with tempfile.TemporaryDirectory() as tmp:
        for r in RENDERERS:  # vtk first: its run's joint angles are where both render
            out = os.path.join(tmp, f"{r}.npz")
            extra = ["--qs", os.path.join(tmp, "qs.npy")] if r != "vtk" else []
            done = subprocess.run([sys.executable, __file__, "--worker", r, "--out", out, *common, *extra],
                                  stderr=subprocess.PIPE, text=True)
            if done.returncode != 0:
                print(f"{r}: not measured: {done.stderr.strip().splitlines()[-1][:300] if done.stderr.strip() else done.returncode}")
                continue
            data = np.load(out)
            if r == "vtk":
                np.save(os.path.join(tmp, "qs.npy"), data["run_qs"])
            report["renderers"].append(r)
            dots[r] = {k: data[k] for k in ("run_qs", "run_pixels", "centroids", "ideal")}
            report["cost"][r] = cost = json.loads(str(data["cost"]))
            print(f"{r}: colour {cost['color_ms']:.2f} ms/frame, colour + depth {cost['color_depth_ms']:.2f} ms/frame "
                  f"(640x480, median of {args.frames}, best of {args.repeat})")
            demo = json.loads(str(data["demo"]))
            if demo:
                report["demo"][r] = demo
                print(f"{r}: puma_rendered {demo['simulated_s']:g} s simulated in {demo['wall_s']:.2f} s wall: "
                      f"{demo['realtime_factor']:.2f}x real time")
    if "vtk" in dots:
        report["dots"] = d = compare_dots(dots)
        print(f"dots over {d['frames']} frames of a {args.run_duration:g} s VTK run, re-rendered by each: "
              + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in d.items() if k != "frames"))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=2)


if __name__ == "__main__":
    main()
