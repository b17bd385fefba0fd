"""Save what the camera saw: rendered frames of a run with the detected and desired features.

The frames are re-rendered after the run from the logged joint angles (rendering every frame
during the run already happened; keeping 30 images a second in memory would not pay), and
annotated with the features the extractor measured in that row of the log: a circle per
detected dot (in its colour; a grey X if invalid) and a cross at each desired feature.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

LABELS = {0.0: "start", 0.5: "middle", 1.0: "end"}


def render_at(loop, q) -> np.ndarray:
    """RGB image (H x W x 3 uint8) the loop's rendered camera sees with the arm at ``q`` (rad)."""
    context = loop.diagram.CreateDefaultContext()
    plant = loop.robot.plant
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), loop.robot.model_instance, np.asarray(q, dtype=float))
    sensor = loop.rendered.sensor
    image = sensor.color_image_output_port().Eval(sensor.GetMyContextFromRoot(context))
    return np.array(image.data[:, :, :3], copy=True)


def annotate(rgb: np.ndarray, pixels, valid, desired_pixels, colors, title: str = "") -> Image.Image:
    image = Image.fromarray(rgb)
    draw = ImageDraw.Draw(image)
    radius = 9
    for (u, v), ok, color in zip(np.reshape(pixels, (-1, 2)), valid, colors):
        c = tuple(int(x) for x in color)
        if ok:
            draw.ellipse([u - radius, v - radius, u + radius, v + radius], outline=(0, 0, 0), width=3)
            draw.ellipse([u - radius + 2, v - radius + 2, u + radius - 2, v + radius - 2], outline=c, width=1)
        else:
            draw.line([u - radius, v - radius, u + radius, v + radius], fill=(128, 128, 128), width=2)
            draw.line([u - radius, v + radius, u + radius, v - radius], fill=(128, 128, 128), width=2)
    for u, v in np.reshape(desired_pixels, (-1, 2)):
        draw.line([u - 12, v, u + 12, v], fill=(0, 0, 0), width=2)
        draw.line([u, v - 12, u, v + 12], fill=(0, 0, 0), width=2)
    if title:
        draw.rectangle([0, 0, 8 + 7 * len(title), 18], fill=(255, 255, 255))
        draw.text((4, 3), title, fill=(0, 0, 0))
    return image


def save_camera_frames(result, out: Path) -> list[Path]:
    """Write ``frame_<label>.png`` for the scenario's ``sensor.saved_frames`` (rendered runs)."""
    loop = result.loop
    if loop.rendered is None:
        return []
    log = result.log
    n = loop.robot.arm.num_joints
    desired = loop.believed_intrinsics.normalized_to_pixel(loop.desired_features.reshape(-1, 2))
    colors = loop.rendered.extractor.dot_colors
    written = []
    for fraction in result.scenario.sensor.saved_frames:
        k = int(round(fraction * (len(log.t) - 1)))
        q = [log.extra_columns[f"q{j}"][k] for j in range(n)]
        valid = [log.extra_columns[f"valid{i}"][k] > 0.5 for i in range(log.num_points)]
        label = LABELS.get(fraction, f"{fraction:.2f}")
        image = annotate(render_at(loop, q), log.pixels[k], valid, desired, colors,
                         title=f"t = {log.t[k]:.2f} s ({label}): o detected, + desired")
        path = Path(out) / f"frame_{label}.png"
        image.save(path)
        written.append(path)
    return written
