"""index.html: the generic page writer, a simulate run's page (rendered in headless Chromium)
and the analyze page."""

import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest
from headless_chromium import dump_dom, screenshot, visible_text

from drake_vs.cli import main
from drake_vs.html_page import Page, format_value
from drake_vs.outputs import write_results
from drake_vs.scenario import load_scenario, scenario_with
from drake_vs.simulation import simulate

EXTERNAL = re.compile(r'<(script|link|img|iframe)[^>]+(src|href)="(https?:)?//', re.I)


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    result = simulate(scenario_with(load_scenario("tutorial4pts"), **{"simulation.duration": 4.0}))
    written = write_results(result, out)
    return out, result, written


def test_page_escapes_text_and_embeds_images_byte_for_byte(tmp_path):
    png = tmp_path / "x.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    page = Page("a <b> & c", subtitle="s")
    section = page.section("Values")
    section.key_values({"html": "<script>alert(1)</script>", "none": None, "x": 0.000123456, "ok": True})
    section.table(["k", "n"], [["row", 3], ["other", 2.5]])
    section.figure(png, "figure")
    html = page.write(tmp_path / "index.html").read_text()
    assert "<script>alert" not in html and "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "<title>a &lt;b&gt; &amp; c</title>" in html
    assert '<td class="num">0.0001235</td>' in html and '<td class="num">3</td>' in html
    assert "<td>\u2014</td>" in html and "<td>yes</td>" in html
    (data,) = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    assert base64.b64decode(data) == png.read_bytes()
    assert not EXTERNAL.search(html)


def test_format_value():
    assert format_value(1234567.0) == "1.235e+06"
    assert format_value([1.0, None, "a"]) == "[1, \u2014, a]" and format_value([]) == "none"
    assert format_value(float("nan")) == "nan"


def test_run_page_holds_summary_plots_diagram_and_replay_link(run_folder):
    out, result, written = run_folder
    assert [p.name for p in written][-2:] == ["replay.html", "index.html"]
    html = (out / "index.html").read_text()
    summary = json.loads((out / "summary.json").read_text())
    text = visible_text(html)
    for value in (summary["verdict"], summary["reason"], format_value(summary["final_time"]),
                  format_value(summary["final_error_norm"]), format_value(summary["wall_time"])):
        assert value in text, value
    assert 'href="replay.html"' in html
    assert html.count("data:image/png;base64,") == 1  # plot.png (no joints, no frames here)
    assert ("<svg" in html and "ibvs_controller" in html) or "<pre>digraph" in html
    assert not EXTERNAL.search(html)


def test_run_page_renders_in_headless_chromium(run_folder, tmp_path):
    out, result, _ = run_folder
    shot = screenshot(out / "index.html", tmp_path / "index.png", size=(1200, 1600), budget_ms=1000)
    gray = shot.mean(axis=2)
    assert gray.std() > 20, "the page rendered blank"
    assert (gray < 100).mean() > 0.005  # text and plot lines
    text = visible_text(dump_dom(out / "index.html", budget_ms=1000))
    s = result.summary
    for value in (f"{s.scenario}: {s.verdict}", format_value(s.final_time), format_value(s.final_translation_error),
                  format_value(s.integrator_steps)):
        assert value in text, value


def test_analyze_writes_its_page(tmp_path, capsys):
    scenario = tmp_path / "short.yaml"
    scenario.write_text(Path(load_scenario("tutorial4pts").source).read_text().replace("duration: 30.0", "duration: 3.0"))
    assert main(["analyze", str(scenario), "--no-sweep", "--quiet", "--out", str(tmp_path / "stability")]) == 0
    assert "index.html" in capsys.readouterr().out
    html = (tmp_path / "stability" / "index.html").read_text()
    report = json.loads((tmp_path / "stability" / "stability.json").read_text())
    text = visible_text(html)
    assert "Local conditions at the goal" in text and report["local"]["verdict"] in text
    assert format_value(report["continuous_linearization"]["slowest_time_constant_s"]) in text
    assert html.count("data:image/png;base64,") == 3  # eigenvalues.png, lyapunov.png, certified.png
    certified = report["certified_region_of_attraction"]["current"]
    assert "Certified region of attraction" in text and f"<= {certified['max_roll_deg']:.1f} deg" in text
    assert np.isfinite(report["continuous_linearization"]["slowest_time_constant_s"])
