"""The drake-vs command line and the results folder it writes."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from drake_vs.cli import main
from drake_vs.run_log import read_log_csv

from conftest import assert_png_drawn


def test_simulate_writes_log_summary_and_plot(tmp_path, capsys):
    assert main(["simulate", "tutorial4pts", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "verdict    converged" in printed
    header = (tmp_path / "log.csv").read_text().splitlines()[0].split(",")
    expected = (["t"] + [f"{c}{i}" for i in range(4) for c in "xy"] + ["error_norm", "vx", "vy", "vz", "wx", "wy", "wz"]
                + ["p_CO_x", "p_CO_y", "p_CO_z", "theta_u_CO_x", "theta_u_CO_y", "theta_u_CO_z"])
    assert header[:len(expected)] == expected
    cols = read_log_csv(tmp_path / "log.csv")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["converged"] is True and summary["verdict"] == "converged"
    for key in ("reason", "time_error_below_1e-3", "time_error_below_1e-6", "final_error_norm", "final_pose_error",
                "wall_time", "integrator_steps"):
        assert key in summary
    assert summary["final_pose_error"]["translation_m"] < 1e-4
    # The first row is the scenario's initial cMo; error_norm is the norm of the feature columns' error.
    np.testing.assert_allclose([cols["p_CO_x"][0], cols["p_CO_y"][0], cols["p_CO_z"][0]], [0.15, -0.1, 1.0], atol=1e-12)
    np.testing.assert_allclose([cols["theta_u_CO_x"][0], cols["theta_u_CO_y"][0], cols["theta_u_CO_z"][0]],
                               np.radians([10, -10, 50]), atol=1e-9)
    assert summary["time_error_below_1e-6"] == pytest.approx(cols["t"][np.argmax(cols["error_norm"] < 1e-6)])
    assert_png_drawn(tmp_path / "plot.png")


def test_no_plot_writes_the_data_and_the_page_only(tmp_path):
    """``--no-plot`` skips every drawing (the figures and the replay page); a drawing a previous
    run left in the folder is not shown on the new index.html."""
    assert main(["simulate", "tutorial4pts", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "plot.png").is_file() and (tmp_path / "replay.html").is_file()
    html = (tmp_path / "index.html").read_text()
    assert 'href="replay.html"' in html
    assert ("<svg" in html) == (shutil.which("dot") is not None)  # the diagram drawn by Graphviz
    (tmp_path / "index.html").unlink()
    assert main(["simulate", "tutorial4pts", "--out", str(tmp_path), "--no-plot", "--quiet"]) == 0
    html = (tmp_path / "index.html").read_text()
    assert 'href="replay.html"' not in html and "data:image/png;base64," not in html
    assert "<svg" not in html and "Not drawn (--no-plot)" in html and "digraph" in html  # the graph as DOT text
    assert json.loads((tmp_path / "summary.json").read_text())["verdict"] == "converged"


def test_bad_scenario_exits_with_a_message(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ncontroler: {gain: 1}\n")
    assert main(["simulate", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "unknown key 'controler'" in err and "did you mean 'controller'" in err
    assert not (tmp_path / "out").exists()


def test_graph_writes_dot_and_images(tmp_path):
    assert main(["graph", "tutorial4pts", "--out", str(tmp_path / "loop.dot")]) == 0
    dot = (tmp_path / "loop.dot").read_text()
    for name in ("free_camera", "point_camera", "ibvs_controller", "camera_twist", "desired_features"):
        assert name in dot
    if shutil.which("dot"):
        assert (tmp_path / "loop.svg").read_text().lstrip().startswith("<?xml")
        assert_png_drawn(tmp_path / "loop.png")


def test_console_script_is_installed(tmp_path):
    exe = shutil.which("drake-vs") or str(__import__("pathlib").Path(sys.executable).with_name("drake-vs"))
    out = subprocess.run([exe, "list"], capture_output=True, text=True, check=True).stdout
    assert "tutorial4pts" in out and "rot180z" in out


def test_the_command_runs_numpy_on_one_blas_thread_unless_told_otherwise():
    """drake_vs.cli sets OPENBLAS_NUM_THREADS=1 before NumPy loads (no idle BLAS threads, a
    faster start), and keeps a user's own setting."""
    code = ("import os, drake_vs.cli, numpy\n"
            "print(os.environ['OPENBLAS_NUM_THREADS'], len(os.listdir('/proc/self/task')))\n")
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    assert out.split() == ["1", "1"]  # one thread in the process: no OpenBLAS pool
    out = subprocess.run([sys.executable, "-c", code], env={**env, "OPENBLAS_NUM_THREADS": "2"}, capture_output=True,
                         text=True, check=True).stdout
    assert out.split()[0] == "2"
