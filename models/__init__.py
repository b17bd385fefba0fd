"""The model files (Puma 560 URDF, target SDFs), installed as the package ``drake_vs.models``.

This folder stays at the top level of the repository; ``pyproject.toml`` maps it into the
package (``[tool.setuptools.package-dir]``), so editable, sdist and wheel installs all find the
files through ``importlib.resources.files("drake_vs.models")``.  Regenerate them with
``python -m drake_vs.puma560`` and ``python -m drake_vs.target_model``.
"""
