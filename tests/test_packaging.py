"""Packaging and setup: the models are package data, every package is in the wheel, the
README's two commands are the Makefile's, and scripts/find-python finds a Python >= 3.12
where a bare python3.12 fails."""

import fnmatch
import os
import re
import subprocess
import sys
import tomllib
from importlib import resources
from pathlib import Path

from drake_vs import puma560, target_model
from drake_vs.package_data import models_folder

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
SETUPTOOLS = PYPROJECT["tool"]["setuptools"]


def test_models_are_package_data_found_through_importlib_resources():
    folder = resources.files("drake_vs.models")
    names = {p.name for p in folder.iterdir()}
    assert {"puma560.urdf", "target_square_4dots.sdf", "target_object_5dots.sdf"} <= names
    assert models_folder() == Path(str(folder))
    assert target_model.MODELS == models_folder() and puma560.URDF_PATH == models_folder() / "puma560.urdf"
    assert target_model.model_path("target_square_4dots").is_file()


def test_every_package_under_drake_vs_is_listed_for_the_wheel():
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "drake_vs").rglob("__init__.py")}
    listed = set(SETUPTOOLS["packages"])
    missing = found - listed
    assert not missing, f"pyproject.toml [tool.setuptools] packages: add {sorted(missing)}"
    assert listed - found == {"drake_vs.models"}
    assert SETUPTOOLS["package-dir"] == {"drake_vs.models": "models"}
    assert (ROOT / "models" / "__init__.py").is_file()


def test_package_data_covers_every_model_and_scenario():
    data = SETUPTOOLS["package-data"]
    for folder, package, prefix in ((ROOT / "models", "drake_vs.models", ""),
                                    (ROOT / "drake_vs" / "scenarios", "drake_vs", "scenarios/")):
        files = [p for p in folder.iterdir() if p.is_file() and p.suffix != ".py"]
        assert files
        for path in files:
            assert any(fnmatch.fnmatch(prefix + path.name, glob) for glob in data[package]), (
                f"{path.relative_to(ROOT)} is not package data: add a pattern for it in [tool.setuptools.package-data]")


def test_readme_commands_are_the_makefile_targets_and_ci_runs_the_test_one():
    block = re.search(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S).group(1)
    commands = [line for line in block.splitlines() if line.strip() and not line.startswith("#")]
    assert commands == ["make demo", "make test"]
    makefile = (ROOT / "Makefile").read_text()
    assert re.search(r"^demo: venv\n\t\$\(VENV\)/bin/drake-vs simulate$", makefile, flags=re.M)
    assert re.search(r"^test: venv\n\t\$\(VENV\)/bin/python -m pytest \$\(PYTEST_ARGS\)$", makefile, flags=re.M)
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert "make test" in ci, ".ci/run must run the README's test command itself"


def _fake_python(path: Path, script: str) -> Path:
    path.write_text("#!/bin/sh\n" + script + "\n")
    path.chmod(0o755)
    return path


def _find_python(env: dict, *args) -> subprocess.CompletedProcess:
    return subprocess.run([str(ROOT / "scripts" / "find-python"), *args], capture_output=True, text=True,
                          env={"HOME": env.pop("HOME", "/nonexistent"), **env})


def test_find_python_skips_inactive_shims_and_old_pythons_and_finds_pyenvs(tmp_path):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    # An inactive pyenv shim (no PYENV_VERSION) and a Python 3.11: both on PATH, both refused.
    _fake_python(bin_dir / "python3.12", 'echo "pyenv: python3.12: command not found" >&2; exit 127')
    _fake_python(bin_dir / "python3", "exit 1  # sys.version_info < (3, 12)")
    versions = tmp_path / "pyenv" / "versions" / "3.12.9" / "bin"
    versions.mkdir(parents=True)
    (versions / "python3.12").symlink_to(sys.executable)
    env = {"PATH": str(bin_dir), "PYENV_ROOT": str(tmp_path / "pyenv")}
    found = _find_python(dict(env))
    assert found.returncode == 0, found.stderr
    assert found.stdout.strip() == str(versions / "python3.12")
    # Without it, a clear message and a failure.
    (versions / "python3.12").unlink()
    missing = _find_python(dict(env))
    assert missing.returncode == 1 and "no Python >= 3.12 found" in missing.stderr and "PYTHON=" in missing.stderr


def test_find_python_honours_python_and_a_wanted_version(tmp_path):
    env = {"PATH": os.environ["PATH"]}
    assert _find_python({**env, "PYTHON": sys.executable}).stdout.strip() == sys.executable
    bad = _find_python({**env, "PYTHON": str(_fake_python(tmp_path / "old", "exit 1"))})
    assert bad.returncode == 1 and "is not a Python >= 3.12" in bad.stderr
    mine = "%d.%d" % sys.version_info[:2]
    found = _find_python({**env, "PYTHON": sys.executable}, mine)
    assert found.returncode == 0
    none = _find_python({"PATH": str(tmp_path), "PYENV_ROOT": str(tmp_path)}, "3.99")
    assert none.returncode == 1 and "no Python 3.99 found" in none.stderr
