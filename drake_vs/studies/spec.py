"""Sweep specs: the YAML file ``drake-vs sweep`` reads, turned into a list of runs.

::

    scenario: tutorial4pts          # a shipped name, or a path (relative to this file)
    overrides:                      # applied to every run (dotted scenario fields)
      simulation.duration: 10.0
    grid:                           # every combination of these values
      controller.gain: [0.2, 0.5, 1.0]
      controller.depth: [current, desired]
    random:                         # drawn, for every grid point, `samples` times
      samples: 10
      seed: 0
      parameters:
        sensor.calibration_error.fx_scale: {uniform: [0.8, 1.2]}
        sensor.calibration_error.cx_offset: {normal: {mean: 0.0, std: 10.0}}
    seeds: [0, 1]                   # optional: every run once per seed (sensor.noise_seed)

Draws come from ``numpy.random.default_rng(seed)``, one array per parameter in the order
written, so a spec always gives the same runs.  A run's key is a digest of the scenario and its
overrides: a sweep started again (``--out`` the same folder) skips the runs already done, even
after the spec grew.  Every error names the file, the field and the value.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_vs.scenario import Scenario, ScenarioError, load_scenario, scenario_to_yaml, scenario_with
from drake_vs.studies.runs import Run, jsonable

TOP_LEVEL = ("scenario", "overrides", "grid", "random", "seeds", "description")
RANDOM_KEYS = ("samples", "seed", "parameters")
#: Largest number of runs a spec may ask for.
MAX_RUNS = 1_000_000


class SpecError(ScenarioError):
    """A sweep spec that cannot be used; the message names the file, the field and the value."""


@dataclass
class SweepSpecFile:
    """A loaded sweep spec.

    Attributes:
        source: the spec file.
        scenario: the base scenario (with ``overrides`` applied).
        overrides: fixed overrides (dotted field -> value).
        grid: dotted field -> list of values.
        distributions: dotted field -> ``("uniform", low, high)`` or ``("normal", mean, std)``.
        samples, seed: random draws per grid point, and their seed.
        seeds: run seeds (``sensor.noise_seed``), or [None].
    """

    source: str
    scenario: Scenario
    overrides: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    distributions: dict = field(default_factory=dict)
    samples: int = 0
    seed: int = 0
    seeds: list = field(default_factory=lambda: [None])
    description: str = ""

    @property
    def swept(self) -> list[str]:
        """The swept fields, grid first, in the order written."""
        return list(self.grid) + list(self.distributions)

    def runs(self) -> list[Run]:
        """Every run: grid points x draws x seeds."""
        points = [dict(zip(self.grid, values)) for values in itertools.product(*self.grid.values())] or [{}]
        n_draws = self.samples if self.distributions else 1
        total = len(points) * n_draws
        rng = np.random.default_rng(self.seed)
        draws = {}
        for name, (kind, a, b) in self.distributions.items():
            draws[name] = rng.uniform(a, b, total) if kind == "uniform" else rng.normal(a, b, total)
        base_text = scenario_to_yaml(self.scenario)
        runs = []
        for i, point in enumerate(points):
            for j in range(n_draws):
                values = dict(point)
                for name in self.distributions:
                    values[name] = float(draws[name][i * n_draws + j])
                for seed in self.seeds:
                    runs.append(Run(key=_key(base_text, values, seed), scenario=self.scenario, overrides=values,
                                    seed=seed, params=values))
        return runs


def _key(base_text: str, values: dict, seed) -> str:
    text = base_text + json.dumps({k: jsonable(v) for k, v in sorted(values.items())}, sort_keys=True) + repr(seed)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _fail(source: str, path: str, message: str):
    raise SpecError(f"{source}: {path}: {message}")


def _check_field(source: str, scenario: Scenario, where: str, dotted: str) -> None:
    """The dotted name is a scenario field."""
    if not isinstance(dotted, str) or not dotted:
        _fail(source, where, f"a scenario field name (dotted, e.g. controller.gain), got {dotted!r}")
    obj = scenario
    for name in dotted.split("."):
        if obj is None or not hasattr(obj, name) or name.startswith("_") or callable(getattr(obj, name)):
            _fail(source, f"{where}.{dotted}", f"no scenario field '{dotted}' (see docs/scenarios.md)")
        obj = getattr(obj, name)


def _check_value(source: str, scenario: Scenario, where: str, dotted: str, value) -> None:
    try:
        scenario_with(scenario, **{dotted: value})
    except ScenarioError as error:
        _fail(source, where, f"{value!r}: {str(error).split(': ', 1)[-1]}")


def _number(source: str, where: str, value, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        _fail(source, where, f"expected a finite number, got {value!r}")
    if positive and value < 0:
        _fail(source, where, f"must be >= 0, got {value!r}")
    return float(value)


def _distribution(source: str, where: str, raw) -> tuple:
    if not isinstance(raw, dict) or len(raw) != 1 or next(iter(raw)) not in ("uniform", "normal"):
        _fail(source, where, f"expected {{uniform: [low, high]}} or {{normal: {{mean: m, std: s}}}}, got {raw!r}")
    kind, args = next(iter(raw.items()))
    if kind == "uniform":
        if not isinstance(args, list) or len(args) != 2:
            _fail(source, f"{where}.uniform", f"expected [low, high], got {args!r}")
        low, high = (_number(source, f"{where}.uniform[{k}]", v) for k, v in enumerate(args))
        if not low <= high:
            _fail(source, f"{where}.uniform", f"low must not exceed high, got {args!r}")
        return ("uniform", low, high)
    if not isinstance(args, dict) or set(args) != {"mean", "std"}:
        _fail(source, f"{where}.normal", f"expected {{mean: m, std: s}}, got {args!r}")
    return ("normal", _number(source, f"{where}.normal.mean", args["mean"]),
            _number(source, f"{where}.normal.std", args["std"], positive=True))


def _whole(source: str, where: str, value, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        _fail(source, where, f"expected a whole number in [{low}, {high}], got {value!r}")
    return value


def load_sweep_spec(path) -> SweepSpecFile:
    """Read and check a sweep spec (see the module docstring)."""
    from pydrake.common.yaml import yaml_load_data

    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise SpecError(f"{source}: no such sweep spec file")
    try:
        raw = yaml_load_data(path.read_text())
    except Exception as error:
        raise SpecError(f"{source}: not valid YAML: {error}") from error
    if not isinstance(raw, dict):
        raise SpecError(f"{source}: a sweep spec is a mapping with 'scenario' and 'grid' and/or 'random', "
                        f"got {type(raw).__name__}")
    for key in raw:
        if key not in TOP_LEVEL:
            _fail(source, str(key), f"unknown key; expected one of {', '.join(TOP_LEVEL)}")
    if "scenario" not in raw:
        raise SpecError(f"{source}: scenario: missing (a shipped scenario name or a YAML path)")
    name = raw["scenario"]
    if not isinstance(name, str):
        _fail(source, "scenario", f"expected a scenario name or path, got {name!r}")
    candidate = path.parent / name
    try:
        scenario = load_scenario(candidate if candidate.suffix in (".yaml", ".yml") and candidate.is_file() else name)
    except ScenarioError as error:
        _fail(source, "scenario", f"{name!r}: {error}")
    overrides = raw.get("overrides") or {}
    if not isinstance(overrides, dict):
        _fail(source, "overrides", f"expected a mapping of dotted fields to values, got {overrides!r}")
    for dotted, value in overrides.items():
        _check_field(source, scenario, "overrides", dotted)
        _check_value(source, scenario, f"overrides.{dotted}", dotted, value)
    if overrides:
        scenario = scenario_with(scenario, **overrides)
    grid = raw.get("grid") or {}
    if not isinstance(grid, dict):
        _fail(source, "grid", f"expected a mapping of dotted fields to lists of values, got {grid!r}")
    for dotted, values in grid.items():
        _check_field(source, scenario, "grid", dotted)
        if not isinstance(values, list) or not values:
            _fail(source, f"grid.{dotted}", f"expected a non-empty list of values, got {values!r}")
        for k, value in enumerate(values):
            _check_value(source, scenario, f"grid.{dotted}[{k}]", dotted, value)
    spec = SweepSpecFile(source=source, scenario=scenario, overrides=dict(overrides), grid=dict(grid),
                         description=str(raw.get("description", "")))
    random = raw.get("random")
    if random is not None:
        if not isinstance(random, dict):
            _fail(source, "random", f"expected a mapping with samples, seed, parameters, got {random!r}")
        for key in random:
            if key not in RANDOM_KEYS:
                _fail(source, f"random.{key}", f"unknown key; expected one of {', '.join(RANDOM_KEYS)}")
        spec.samples = _whole(source, "random.samples", random.get("samples"), 1, MAX_RUNS)
        spec.seed = _whole(source, "random.seed", random.get("seed", 0), 0, 2**63 - 1)
        parameters = random.get("parameters")
        if not isinstance(parameters, dict) or not parameters:
            _fail(source, "random.parameters", f"expected a mapping of dotted fields to distributions, got {parameters!r}")
        for dotted, dist in parameters.items():
            _check_field(source, scenario, "random.parameters", dotted)
            if dotted in grid:
                _fail(source, f"random.parameters.{dotted}", "is also in grid (sweep a field one way)")
            spec.distributions[dotted] = _distribution(source, f"random.parameters.{dotted}", dist)
    if not spec.grid and not spec.distributions:
        raise SpecError(f"{source}: nothing to sweep: give a grid and/or random parameters")
    seeds = raw.get("seeds")
    if seeds is not None:
        if not isinstance(seeds, list) or not seeds:
            _fail(source, "seeds", f"expected a non-empty list of whole numbers, got {seeds!r}")
        spec.seeds = [_whole(source, f"seeds[{k}]", s, 0, 2**63 - 1) for k, s in enumerate(seeds)]
    size = int(np.prod([len(v) for v in grid.values()])) * max(spec.samples, 1) * len(spec.seeds)
    if size > MAX_RUNS:
        raise SpecError(f"{source}: the spec asks for {size} runs; the bound is {MAX_RUNS}")
    return spec
