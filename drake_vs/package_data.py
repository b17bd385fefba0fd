"""Where the package's data files are: the models (URDF, SDF), found through importlib.resources.

The models live in the repository's top-level ``models/`` folder, which ``pyproject.toml``
installs as the package ``drake_vs.models``; editable, sdist and wheel installs all resolve it
here.  Code run from a bare checkout (``PYTHONPATH=.``, no install) falls back to the folder
next to the package.
"""

from __future__ import annotations

import functools
from pathlib import Path

MODELS_PACKAGE = "drake_vs.models"


@functools.cache
def models_folder() -> Path:
    """The folder holding ``puma560.urdf`` and the target SDFs (a real directory: the package
    is never zipped, Drake's parser needs file paths)."""
    from importlib import resources  # at first use: it imports zipfile and its readers

    try:
        return Path(str(resources.files(MODELS_PACKAGE)))
    except ModuleNotFoundError:  # a bare checkout on sys.path, not installed
        return Path(__file__).resolve().parents[1] / "models"
