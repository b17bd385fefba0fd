"""SciPy's LAPACK and BLAS wrappers (``dgesdd``, ``dgemv``, ...) without importing ``scipy.linalg`` (start-up time).

``scipy.linalg.lapack.dgesdd`` is the function of the extension module
``scipy.linalg._flapack``; importing it through ``scipy.linalg`` also imports SciPy's
array-API layer (and ``numpy.testing`` with it), about 0.1-0.4 s of CPU at start-up.  This
module loads the same extension module from its file, so the functions are the very same
objects' code (same LAPACK, bit-identical results); if that fails for any reason (another
SciPy layout), it imports ``scipy.linalg.lapack`` as usual.  A later ``import scipy.linalg``
reuses the module loaded here (it is registered under its own name in ``sys.modules``).
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import sys
from pathlib import Path


def _extension(stem: str, fallback: str):
    """SciPy's extension module ``scipy.linalg.<stem>``, loaded from its file (or through the
    public module ``scipy.linalg.<fallback>`` if that fails)."""
    name = f"scipy.linalg.{stem}"
    if name in sys.modules:
        return sys.modules[name]
    try:
        import scipy  # the top-level package only: cheap

        folder = Path(scipy.__file__).parent / "linalg"
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            path = folder / f"{stem}{suffix}"
            if path.is_file():
                loader = importlib.machinery.ExtensionFileLoader(name, str(path))
                module = importlib.util.module_from_spec(importlib.util.spec_from_loader(name, loader))
                loader.exec_module(module)
                sys.modules[name] = module
                return module
    except Exception:  # noqa: BLE001  (any failure: the ordinary import below)
        pass
    return importlib.import_module(f"scipy.linalg.{fallback}")


_module = _extension("_flapack", "lapack")
_blas = _extension("_fblas", "blas")
dgesdd = _module.dgesdd
dgemv = _blas.dgemv
ddot = _blas.ddot
dposv = _module.dposv
dsyevd = _module.dsyevd
dgeev = _module.dgeev

__all__ = ["ddot", "dgeev", "dgemv", "dgesdd", "dposv", "dsyevd"]
