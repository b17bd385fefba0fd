"""sensor.renderer: VTK (the headless default) or RenderEngineGl (needs an X display)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drake_vs.scenario import ScenarioError, load_scenario, scenario_with, shipped_scenario_path
from drake_vs.scenario import sensor as sensor_schema


def test_the_renderer_defaults_to_vtk_and_an_unknown_one_names_the_field():
    from drake_vs import rendering

    assert sensor_schema.RENDERERS == rendering.RENDERERS and set(rendering.PIXEL_OFFSETS) == set(rendering.RENDERERS)
    assert load_scenario("puma_rendered").sensor.renderer == "vtk" == rendering.RENDERER
    with pytest.raises(ScenarioError, match=r"sensor.renderer: unknown renderer 'ogre'; expected 'vtk' or 'gl'"):
        scenario_with(load_scenario("puma_rendered"), **{"sensor.renderer": "ogre"})


def test_gl_without_a_display_is_a_clear_scenario_error(tmp_path, monkeypatch, capsys):
    from pydrake.geometry import SceneGraph

    from drake_vs.cli import main
    from drake_vs.rendering import RendererUnavailable, add_renderer

    monkeypatch.delenv("DISPLAY", raising=False)
    try:
        add_renderer(SceneGraph(), "gl")
    except RendererUnavailable as error:
        assert "xvfb-run" in str(error) and "sensor.renderer: vtk" in str(error)
    else:
        pytest.skip("this process already has an X display open (RenderEngineGl keeps it)")
    text = shipped_scenario_path("puma_rendered").read_text()
    path = tmp_path / "gl.yaml"
    path.write_text(text.replace("  kind: rendered\n", "  kind: rendered\n  renderer: gl\n"))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("drake-vs: error: ") and "sensor.renderer: gl needs an X display" in err


_CENTROIDS_AT_START = """
import json, sys
from drake_vs import load_scenario, scenario_with
from drake_vs.dots import DotDetector
from drake_vs.loops import build_loop
loop = build_loop(scenario_with(load_scenario("puma_rendered"), **{"sensor.renderer": sys.argv[1]}))
sensor = loop.rendered.sensor
image = sensor.color_image_output_port().Eval(sensor.GetMyContextFromRoot(loop.diagram.CreateDefaultContext())).data
found = DotDetector(loop.rendered.extractor.dot_colors).detect(image)
print(json.dumps({"valid": found.valid.tolist(), "centroids": found.centroids.tolist()}))
"""


@pytest.mark.skipif(not os.environ.get("DISPLAY"), reason="RenderEngineGl needs an X display (xvfb-run)")
def test_gl_renders_the_dots_where_vtk_does():
    """Same CameraInfo compensation (half a pixel) for both engines: their centroids agree to
    a tenth of a pixel (benchmarks/bench_renderers.py: 0.09 px at worst; not bit-identical).
    One process per engine: RenderEngineGl (GLX) and RenderEngineVtk (EGL) clash in one."""
    found = {}
    for renderer in ("vtk", "gl"):
        done = subprocess.run([sys.executable, "-c", _CENTROIDS_AT_START, renderer], capture_output=True, text=True,
                              timeout=300, cwd=Path(__file__).resolve().parents[1])
        assert done.returncode == 0, done.stderr[-2000:]
        found[renderer] = json.loads(done.stdout.strip().splitlines()[-1])
        assert all(found[renderer]["valid"]), found
    np.testing.assert_allclose(found["gl"]["centroids"], found["vtk"]["centroids"], atol=0.1)
