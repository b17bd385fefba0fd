"""The wheel is complete: built from the checkout and from an sdist, installed in a fresh venv
and run from outside the checkout, a rendered arm scenario (which needs the URDF and the
target SDF) runs and writes its results.

Slow (46 s of CPU, 1 to 3 min: two wheel builds in isolated build environments, a venv): it runs with
``make test-slow`` (``DRAKE_VS_SLOW_TESTS=1``), as ``.ci/run`` does.  The fresh venv gets
drake and the other dependencies from this environment through a ``.pth`` file (nothing is
downloaded again); the package itself comes only from the wheel.
"""

import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(os.environ.get("DRAKE_VS_SLOW_TESTS") != "1",
                                reason="slow (1-3 min): run with `make test-slow`")

ROOT = Path(__file__).resolve().parents[1]

RUN = """
import json, sys
import drake_vs, drake_vs.package_data as data
from drake_vs import load_scenario, scenario_with, simulate
from drake_vs.outputs import write_results
scenario = scenario_with(load_scenario("puma_rendered"), **{"simulation.duration": 0.2})
result = simulate(scenario)
written = write_results(result, "out", replay=False)
print(json.dumps({"package": drake_vs.__file__, "models": str(data.models_folder()),
                  "scenario": str(scenario.source), "rows": result.summary.rows,
                  "written": [p.name for p in written]}))
"""


def run(*args, **kwargs):
    return subprocess.run([str(a) for a in args], check=True, capture_output=True, text=True, **kwargs)


def wheel_files(wheel: Path) -> set[str]:
    with zipfile.ZipFile(wheel) as z:
        return set(z.namelist())


def fresh_venv(path: Path) -> Path:
    run(sys._base_executable, "-m", "venv", path)
    python = path / "bin" / "python"
    site = run(python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])").stdout.strip()
    # Dependencies from this environment, after the venv's own site-packages (so the wheel's
    # drake_vs wins; the editable install's finder here is not activated by a plain path).
    Path(site, "_test_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return python


def test_wheel_from_checkout_and_sdist_installs_and_runs_a_rendered_scenario(tmp_path):
    dist = tmp_path / "dist"
    run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", dist, ROOT)
    (wheel,) = dist.glob("drake_vs-*.whl")
    names = wheel_files(wheel)
    sources = {str(p.relative_to(ROOT)) for p in (ROOT / "drake_vs").rglob("*.py")}
    assert sources <= names, f"missing from the wheel: {sorted(sources - names)}"
    for name in ("drake_vs/models/puma560.urdf", "drake_vs/models/target_square_4dots.sdf",
                 "drake_vs/models/target_object_5dots.sdf", "drake_vs/scenarios/puma_rendered.yaml"):
        assert name in names

    python = fresh_venv(tmp_path / "venv")
    run(python, "-m", "pip", "install", "-q", "--no-deps", "--no-index", wheel)
    work = tmp_path / "elsewhere"
    work.mkdir()
    import json

    out = json.loads(run(python, "-c", RUN, cwd=work).stdout.strip().splitlines()[-1])
    venv = str(tmp_path / "venv")
    assert out["package"].startswith(venv) and out["models"].startswith(venv) and out["scenario"].startswith(venv)
    assert out["rows"] > 1
    assert {"log.csv", "summary.json", "plot.png", "frame_start.png", "index.html"} <= set(out["written"])
    listed = run(tmp_path / "venv" / "bin" / "drake-vs", "list", cwd=work).stdout
    assert "puma_rendered" in listed

    # The sdist carries the models too: a wheel built from it has the same files.
    run(python, "-m", "pip", "install", "-q", "build")
    run(python, "-m", "build", "--sdist", "--outdir", tmp_path / "sdist", ROOT)
    (sdist,) = (tmp_path / "sdist").glob("drake_vs-*.tar.gz")
    run(python, "-m", "pip", "wheel", "--no-deps", "-q", "-w", tmp_path / "from_sdist", sdist)
    (rebuilt,) = (tmp_path / "from_sdist").glob("drake_vs-*.whl")
    assert wheel_files(rebuilt) == names
