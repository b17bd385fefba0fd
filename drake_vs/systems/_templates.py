"""A cheaper, equivalent module lookup for pydrake's templates (start-up time).

pydrake's ``TemplateSystem`` finds the module that defines a template, and the scope of the
``ToScalarType`` methods it adds to every instantiation, with
``inspect.getmodule(inspect.stack()[frame][0])``: ``inspect.stack()`` reads the source lines of
every frame on the stack and ``getmodule`` scans ``sys.modules``, about 10-40 ms per call at
import time (two calls per instantiated system even with ``scope=``).  :func:`install` replaces
that helper (``pydrake.common.cpp_template._get_module_from_stack``) with one that reads the same
frame's module from its globals, falling back to pydrake's own when that module is not in
``sys.modules``.  Same result, microseconds.
"""

from __future__ import annotations

import sys

from pydrake.common import cpp_template

_original = getattr(cpp_template, "_get_module_from_stack", None)


def _get_module_from_stack(frame=2):
    try:
        caller = sys._getframe(frame)
    except ValueError:
        caller = None
    module = sys.modules.get(caller.f_globals.get("__name__")) if caller is not None else None
    if module is None and _original is not None:
        return _original(frame + 1)
    return module


def install() -> None:
    """Use the cheap lookup (idempotent; a no-op if pydrake no longer has the helper)."""
    if _original is not None:
        cpp_template._get_module_from_stack = _get_module_from_stack


install()
