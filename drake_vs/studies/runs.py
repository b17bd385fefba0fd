"""A run of a sweep, and the record it gives.

A :class:`Run` is a scenario, the dotted-key overrides that :func:`~drake_vs.scenario.scenario_with`
takes (``{"controller.gain": 0.8}``), an optional seed and a key that names it in the results
table.  Free-camera runs may also give the camera's start pose (``initial_pose_WC``, the pose
vector ``[qw, qx, qy, qz, px, py, pz]`` of C in W, as :func:`~drake_vs.simulation.simulate`
takes) so that a sweep over start poses reuses one built diagram.

A record is a flat ``dict`` (one row of the results table): the key, the scenario name, the
overrides, the seed, the run's own descriptive ``params``, the verdict and its reason, the
final errors and times, and ``error`` (empty unless the run could not be made or run: a
failing run is a record, not a crashed sweep).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any, Callable

#: Record fields that depend on the machine, not on the run (left out when comparing records).
TIMING_FIELDS = ("wall_time", "worker")

#: Columns every record has, in this order.
RECORD_FIELDS = (
    "key", "scenario", "overrides", "seed", "verdict", "reason", "final_time", "final_error_norm",
    "final_translation_error", "final_rotation_error", "time_error_below_1e_3", "time_error_below_1e_6",
    "integrator_steps", "wall_time", "worker", "error",
)


@dataclass(frozen=True)
class Run:
    """One run of a sweep.

    Attributes:
        key: unique within a sweep; the results table is keyed by it (a resumed sweep skips
            the keys it holds).
        scenario: a :class:`~drake_vs.scenario.Scenario`, or a shipped name or YAML path.
        overrides: dotted field -> value, applied with ``scenario_with``.
        seed: the run's seed: ``sensor.noise_seed`` (the only random draw inside a run), or None
            to keep the scenario's.
        initial_pose_WC: free camera: the start pose vector of C in W (7), or None for the
            scenario's.
        params: what the run stands for (swept values, a perturbation): copied into the record
            as ``param.<name>`` columns.
        metrics: a picklable callable ``metrics(result, run) -> dict`` of extra columns
            (``metric.<name>``), computed from the :class:`~drake_vs.simulation.SimulationResult`.
    """

    key: str
    scenario: Any
    overrides: dict = field(default_factory=dict)
    seed: int | None = None
    initial_pose_WC: tuple | None = None
    params: dict = field(default_factory=dict)
    metrics: Callable | None = None

    def all_overrides(self) -> dict:
        """The overrides with the seed applied (``sensor.noise_seed``)."""
        out = dict(self.overrides)
        if self.seed is not None:
            out["sensor.noise_seed"] = int(self.seed)
        return out


def jsonable(value):
    """``value`` as JSON can hold it (numbers, strings, lists); anything else as its ``repr``."""
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    if isinstance(value, float):
        return value
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    return repr(value)


def overrides_text(overrides: dict) -> str:
    """The overrides as a JSON object with sorted keys (the ``overrides`` column)."""
    return json.dumps({k: jsonable(v) for k, v in sorted(overrides.items())}, sort_keys=True)


def base_record(run: Run, scenario_name: str) -> dict:
    """A record with the run's identity filled in and every result field empty."""
    record = {name: None for name in RECORD_FIELDS}
    record.update(key=run.key, scenario=scenario_name, overrides=overrides_text(run.overrides), seed=run.seed,
                  error="")
    for name, value in run.params.items():
        record[f"param.{name}"] = jsonable(value)
    return record


def comparable(record: dict) -> dict:
    """A record without its timing fields, NaN made comparable (for executor-independence checks)."""
    return {k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in record.items()
            if k not in TIMING_FIELDS}
