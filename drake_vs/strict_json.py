"""One JSON encoder for every file the tool writes (summary.json, stability.json, ...).

Strict JSON: NumPy scalars and arrays become numbers and lists, and a non-finite number (NaN,
inf) becomes ``null``; Python's ``json`` would otherwise write ``NaN``/``Infinity``, which
other JSON readers reject.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np


def jsonable(value):
    """``value`` with NumPy types converted and non-finite floats replaced by None (recursively)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(data) -> str:
    """Indented strict JSON text of ``data`` (raises on a type JSON has no form for)."""
    return json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n"


def write_json(path: Path, data) -> None:
    Path(path).write_text(dumps(data))
