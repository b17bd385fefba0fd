"""Where the CPU of ``drake-vs simulate tutorial4pts --no-plot`` goes, and the import floors.

Run:  python benchmarks/bench_startup.py [--repeat 5]

1. CPU time (user + sys of the child, best of ``--repeat``) of the whole command, and of
   processes that only import: nothing, numpy, pydrake's framework, scipy.linalg, matplotlib,
   drake_vs, the CLI module.
2. ``python -X importtime -c "import drake_vs.cli"``: the modules with the most own import
   time, and the cumulative time of the heavy packages.
3. The cost of one ``TemplateSystem.define`` with and without ``scope=`` (without it pydrake
   calls ``inspect.stack()``, which reads the source of every frame on the stack).
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time

COMMANDS = [
    ("python -c pass", [sys.executable, "-c", "pass"]),
    ("import numpy", [sys.executable, "-c", "import numpy"]),
    ("import pydrake.systems.framework", [sys.executable, "-c", "import pydrake.systems.framework"]),
    ("import pydrake.systems.analysis + primitives", [sys.executable, "-c",
                                                     "import pydrake.systems.analysis, pydrake.systems.primitives"]),
    ("import scipy.linalg", [sys.executable, "-c", "import scipy.linalg"]),
    ("import matplotlib.pyplot", [sys.executable, "-c", "import matplotlib; matplotlib.use('Agg'); import matplotlib.pyplot"]),
    ("import drake_vs.kernels (the extension)", [sys.executable, "-c", "import drake_vs.kernels"]),
    ("import drake_vs.cli", [sys.executable, "-c", "import drake_vs.cli"]),
]


def child_cpu(cmd, cwd) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, cwd=cwd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def import_profile(cwd, top: int = 15):
    out = subprocess.run([sys.executable, "-X", "importtime", "-c", "import drake_vs.cli"], cwd=cwd,
                         capture_output=True, text=True, check=True).stderr
    rows = []
    for line in out.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|(\s*)(\S+)", line)
        if m:
            rows.append((int(m.group(1)), int(m.group(2)), len(m.group(3)), m.group(4)))
    own = sorted(rows, key=lambda r: -r[0])[:top]
    packages = {}
    for self_us, cumulative_us, _, name in rows:
        root = name.split(".")[0]
        if name in ("numpy", "scipy.linalg", "scipy.ndimage", "pydrake", "matplotlib", "pydrake.systems.framework",
                    "pydrake.multibody.plant", "drake_vs.scenario", "drake_vs.systems", "drake_vs.control_law",
                    "drake_vs.dots", "PIL.Image", "yaml") or root == "matplotlib" and name == "matplotlib":
            packages[name] = max(packages.get(name, 0), cumulative_us)
    total = max(r[1] for r in rows)
    return own, packages, total


def template_define_cost(repeat: int = 5):
    """Seconds of one TemplateSystem.define without and with scope= (called from a deep-ish stack)."""
    from pydrake.systems.framework import LeafSystem_
    from pydrake.systems.scalar_conversion import TemplateSystem

    def define(with_scope):
        kwargs = {"scope": globals()} if with_scope else {}

        @TemplateSystem.define("Probe_", **kwargs)
        def Probe_(T):
            class Impl(LeafSystem_[T]):
                def _construct(self, converter=None):
                    LeafSystem_[T].__init__(self, converter=converter)

                def _construct_copy(self, other, converter=None):
                    Impl._construct(self, converter=converter)

            return Impl

        return Probe_

    def timed(with_scope):
        best = float("inf")
        for _ in range(repeat):
            start = time.process_time()
            define(with_scope)
            best = min(best, time.process_time() - start)
        return best

    return timed(False), timed(True)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    cli = shutil.which("drake-vs") or os.path.join(os.path.dirname(sys.executable), "drake-vs")
    with tempfile.TemporaryDirectory() as work:
        commands = COMMANDS + [("drake-vs simulate tutorial4pts --no-plot", [cli, "simulate", "tutorial4pts",
                                                                             "--no-plot", "--out", work])]
        best = {label: float("inf") for label, _ in commands}
        for _ in range(args.repeat):  # interleaved rounds
            for label, cmd in commands:
                best[label] = min(best[label], child_cpu(cmd, work))
        print(f"CPU time (user + sys), best of {args.repeat}:")
        for label, t in best.items():
            print(f"  {label:48s} {t:6.3f} s")
        own, packages, total = import_profile(work)
    print(f"\npython -X importtime -c 'import drake_vs.cli': {total / 1e6:.3f} s in all; heavy packages (cumulative):")
    for name, us in sorted(packages.items(), key=lambda item: -item[1]):
        print(f"  {us / 1e6:6.3f} s  {name}")
    print("modules with the most own import time:")
    for self_us, _, _, name in own:
        print(f"  {self_us / 1e6:6.3f} s  {name}")
    without, with_scope = template_define_cost()
    print(f"\nTemplateSystem.define: {without * 1e3:.1f} ms without scope=, {with_scope * 1e3:.2f} ms with scope= "
          f"(drake_vs defines 5 templated systems at import)")


if __name__ == "__main__":
    main()
