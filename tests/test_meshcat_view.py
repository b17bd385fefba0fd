"""Meshcat: the live views attached to today's loops change nothing in the run and draw it;
replay.html holds the recorded animation and, in headless Chromium, draws the robot."""

import base64
import re

import numpy as np
import pytest
from headless_chromium import dump_dom, screenshot, without_scripts
from pydrake.geometry import Meshcat

from drake_vs.meshcat_view import write_replay
from drake_vs.scenario import load_scenario, scenario_with
from drake_vs.simulation import simulate
from drake_vs.views import RunViews

LINKS = [f"puma_link{i}" for i in range(1, 7)]


@pytest.fixture(scope="module")
def arm_run():
    return simulate(scenario_with(load_scenario("puma_eye_in_hand"), **{"simulation.duration": 0.4}))


def commands(page: str) -> bytes:
    """The Meshcat commands a StaticHtml page carries (base64 msgpack data URIs), decoded."""
    return b"".join(base64.b64decode(m) for m in re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', page))


def test_live_views_change_nothing_and_draw_the_free_camera():
    scenario = scenario_with(load_scenario("tutorial4pts"), **{"simulation.duration": 1.0})
    plain = simulate(scenario)
    views = RunViews(scenario, meshcat=True)
    assert views.url.startswith("http://")
    viewed = simulate(scenario, **views.hooks())
    views.close()
    assert viewed.loop.diagram.HasSubsystemNamed("camera_overlay")
    assert not plain.loop.diagram.HasSubsystemNamed("camera_overlay")
    np.testing.assert_array_equal(viewed.log.features, plain.log.features)
    np.testing.assert_array_equal(viewed.log.pose_WC, plain.log.pose_WC)
    assert viewed.summary.integrator_steps == plain.summary.integrator_steps
    for path in ("camera", "camera/frustum", "target/point0", "rays/ray3", "path"):
        assert views.meshcat.HasPath(f"/drake_vs/{path}"), path
    # One path vertex per controller sample, at the camera's logged positions.
    np.testing.assert_allclose(np.array(views.overlay._path), plain.log.pose_WC[:, 4:], atol=1e-12)


def test_live_views_show_the_robot_through_meshcat_visualizer(arm_run):
    scenario = arm_run.scenario
    views = RunViews(scenario, meshcat=True, realtime=True)
    made = []
    simulate(scenario, extend=views.extend,
             configure=lambda simulator, loop: (views.configure(simulator, loop), made.append(simulator)))
    assert made and made[0].get_target_realtime_rate() == 1.0
    for link in LINKS:
        assert views.meshcat.HasPath(f"/drake/visualizer/puma560/{link}"), link
    assert views.meshcat.HasPath("/drake_vs/camera/frustum")


def test_extend_gets_the_loops_own_ports_before_the_build():
    from drake_vs.loops import ViewPorts, build_loop

    seen = []
    loop = build_loop(load_scenario("puma_eye_to_hand"), extend=lambda builder, ports: seen.append((builder, ports)))
    (builder, ports), = seen
    assert isinstance(ports, ViewPorts) and ports.scene_graph is not None
    assert ports.camera_pose.get_system().get_name() == "arm_frame_poses"
    np.testing.assert_array_equal(ports.p_OP, loop.point_camera.p_OP)
    assert ports.period == loop.scenario.controller.period
    assert ports.frustum_depth == pytest.approx(loop.desired_depths.mean())


def test_replay_page_holds_the_recorded_run(tmp_path, arm_run):
    path = write_replay(arm_run, tmp_path / "replay.html")
    page = path.read_text()
    assert page.startswith("<!DOCTYPE html>") or page.lstrip().startswith("<")
    # Nothing loaded from the network: no external script, style or image (the viewer's
    # JavaScript, three.js included, is inlined).
    assert not re.search(r'<(script|link|img)[^>]+(src|href)="https?://', page)
    data = commands(page)
    assert b"set_animation" in data
    for name in [b"/drake_vs/camera", b"/drake_vs/rays/ray0", *(f"/{link}".encode() for link in LINKS)]:
        assert name in data, name


def test_replay_renders_the_robot_in_headless_chromium(tmp_path, arm_run):
    replay = write_replay(arm_run, tmp_path / "replay.html")
    empty = tmp_path / "empty.html"
    empty.write_text(Meshcat().StaticHtml())
    # A virtual-time budget shorter than the recorded 0.4 s: Chromium 156 never returns when the
    # budget outlasts a Meshcat animation (seen with 450 ms and more; 300 ms takes ~6 s).
    shot = screenshot(replay, tmp_path / "replay.png", budget_ms=300)
    blank = screenshot(empty, tmp_path / "empty.png")
    assert shot.reshape(-1, 3).std(axis=0).max() > 5, "the screenshot is uniform"
    changed = np.abs(shot.astype(int) - blank.astype(int)).max(axis=2) > 30
    assert changed.mean() > 0.01, f"only {changed.mean():.2%} of the pixels differ from an empty Meshcat"
    # The viewer's scene tree (its GUI, built by the page's JavaScript) lists the robot's links.
    titles = re.findall(r'<li class="title">([^<]+)</li>', without_scripts(dump_dom(replay)))
    for name in [*LINKS, "drake_vs", "camera", "rays"]:
        assert name in titles, f"{name} not in the scene tree"


@pytest.mark.parametrize("name, valid_from", [("moving_target", "point_camera"), ("puma_dynamic_vs", "point_camera"),
                                              ("puma_rendered", "feature_extractor")])
def test_views_attach_to_every_kind_of_loop(name, valid_from):
    from drake_vs.loops import build_loop

    scenario = load_scenario(name)
    views = RunViews(scenario, meshcat=True)
    loop = build_loop(scenario, extend=views.extend)
    diagram = loop.diagram
    assert diagram.HasSubsystemNamed("camera_overlay")
    graph = diagram.GetGraphvizString()
    overlay = diagram.GetSubsystemByName("camera_overlay")
    context = diagram.CreateDefaultContext()
    valid = overlay.GetInputPort("feature_valid").Eval(overlay.GetMyContextFromRoot(context))
    assert valid.shape == (len(loop.point_camera.p_OP),) and valid_from in graph
    assert diagram.HasSubsystemNamed("meshcat_visualizer(visualizer)") == (scenario.robot is not None)
