"""Build of the compiled kernels (drake_vs.kernels._native); everything else is in pyproject.toml.

The extension is optional: if it cannot be compiled, the install goes on without it and
drake_vs uses its pure-Python numerics (drake_vs.kernels says so in one warning line).
"""

from pathlib import Path

from pybind11.setup_helpers import Pybind11Extension, build_ext
from setuptools import setup

SRC = Path("drake_vs/kernels/src")

native = Pybind11Extension(
    "drake_vs.kernels._native",
    sources=[str(SRC / "module.cpp"), str(SRC / "dots_bindings.cpp"), str(SRC / "servo_laws_bindings.cpp")],
    depends=[str(p) for p in sorted(SRC.glob("*.hpp"))],
    include_dirs=[str(SRC)],
    cxx_std=17,
    # No fused multiply-adds (aarch64 would contract by default): the kernels round like the
    # Python path they are tested against, on every architecture.
    extra_compile_args=["-O2", "-ffp-contract=off"],
    optional=True,
)

setup(ext_modules=[native], cmdclass={"build_ext": build_ext})
