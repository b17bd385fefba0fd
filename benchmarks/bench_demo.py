"""Speed of the default demo (puma_rendered): wall time per simulated second, and where it goes.

Run:  python benchmarks/bench_demo.py [--duration 5] [--repeat 2] [--json out.json]

The full loop: Puma 560 plant at 1 kHz, VTK-rendered 640x480 colour and depth at 30 fps, dot
extraction, IBVS, differential IK, computed torque.  Times ``Simulator.AdvanceTo`` only, on
one core; early stopping disabled.  Compares with the same scenario on the ideal camera, so
the difference is the price of rendering and extracting.

The renderer's floor: in one more run, the colour and depth images each frame's extraction
reads are evaluated first and timed (the first evaluation renders; the extractor then reads
the cached images).  ``duration / (sum of render times)`` is the real-time factor the loop
could reach if everything but VTK's rendering were free.
"""

from __future__ import annotations

import argparse
import json
import time

from drake_vs import load_scenario, scenario_with

from _timing import best_run, pin_to_one_core


def wall(scenario, duration, repeat):
    return best_run(scenario, duration, repeat)[0]


def render_times(scenario) -> tuple[float, float, int]:
    """``(colour s, depth s, frames)``: the time VTK takes to render the images the extractor
    reads, summed over a run of ``scenario``."""
    from drake_vs.simulation import simulate
    from drake_vs.systems import feature_extractor

    measure = feature_extractor.FeatureExtractor.measure
    totals = [0.0, 0.0, 0]

    def timed(self, context):
        start = time.perf_counter()
        self.color_image_input.Eval(context)
        middle = time.perf_counter()
        if self.depth_image_input.HasValue(context):
            self.depth_image_input.Eval(context)
        totals[0] += middle - start
        totals[1] += time.perf_counter() - middle
        totals[2] += 1
        return measure(self, context)

    feature_extractor.FeatureExtractor.measure = timed
    try:
        simulate(scenario)
    finally:
        feature_extractor.FeatureExtractor.measure = measure
    return totals[0], totals[1], totals[2]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    pin_to_one_core()
    base = {"simulation.duration": args.duration, "simulation.stop_tolerance": 0.0}
    rendered = scenario_with(load_scenario("puma_rendered"), **base)
    ideal = scenario_with(load_scenario("puma_eye_in_hand"), **base)
    t_rendered = wall(rendered, args.duration, args.repeat)
    t_model_depth = wall(scenario_with(rendered, **{"sensor.depth_source": "model"}), args.duration, args.repeat)
    t_ideal = wall(ideal, args.duration, args.repeat)
    frames = round(args.duration * 30) + 1
    per_frame = (t_rendered - t_ideal) / frames
    print(f"puma_rendered (640x480, 30 fps): {t_rendered:.2f} s wall for {args.duration:g} s simulated "
          f"= {args.duration / t_rendered:.2f}x real time")
    print(f"  depths from the model (no depth render): {t_model_depth:.2f} s = {args.duration / t_model_depth:.2f}x real time")
    print(f"same loop, ideal camera:         {t_ideal:.2f} s wall = {args.duration / t_ideal:.1f}x real time")
    print(f"rendering + extraction cost:     {per_frame * 1e3:.1f} ms per frame ({frames} frames)")
    colour, depth, rendered_frames = render_times(rendered)
    floor = args.duration / (colour + depth)
    print(f"VTK's renders alone:             colour {colour / rendered_frames * 1e3:.1f} + depth "
          f"{depth / rendered_frames * 1e3:.1f} ms per frame ({rendered_frames} frames): the renderer's floor is "
          f"{floor:.2f}x real time (colour only: {args.duration / colour:.2f}x)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rendered_s": t_rendered, "rendered_model_depth_s": t_model_depth, "ideal_s": t_ideal, "duration": args.duration,
                       "real_time_factor": args.duration / t_rendered, "ms_per_frame": per_frame * 1e3,
                       "render_colour_s": colour, "render_depth_s": depth, "renderer_floor_real_time": floor}, f, indent=2)


if __name__ == "__main__":
    main()
