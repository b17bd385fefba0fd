# The README's two commands: `make demo` and `make test`.  Both create .venv first (with a
# Python >= 3.12 found by scripts/find-python; override with PYTHON=/path/to/python3.x).
#
#   make demo         the default demo (Puma 560, rendered camera) -> results/puma_rendered/
#   make test         the test suite (what .ci/run runs)
#   make test-slow    the slow test: the wheel built, installed in a fresh venv and run (1-3 min)
#   make wheel        dist/drake_vs-*.whl
#   make venv         just the environment
#
# VENV=.venv313 PYTHON=python3.13 make test   runs the suite in another environment.

VENV ?= .venv
PYTEST_ARGS ?= -n 2 -q

.PHONY: demo test test-slow wheel venv clean

venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml scripts/bootstrap
	scripts/bootstrap $(VENV)

demo: venv
	$(VENV)/bin/drake-vs simulate

test: venv
	$(VENV)/bin/python -m pytest $(PYTEST_ARGS)

test-slow: venv
	DRAKE_VS_SLOW_TESTS=1 $(VENV)/bin/python -m pytest -q tests/test_wheel.py

wheel: venv
	$(VENV)/bin/python -m pip wheel --no-deps -w dist .

clean:
	rm -rf build dist *.egg-info
