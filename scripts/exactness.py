"""Exactness guard for a change: capture every shipped scenario's log columns (and a few
variants), its integrator step count and its verdict into DIR/*.npz before the change, and
compare the changed checkout's runs against the capture after it (each column to 1e-12
relative to its largest magnitude, the verdict and reason exactly).

    .venv/bin/python scripts/exactness.py capture /tmp/before    # on the commit before
    .venv/bin/python scripts/exactness.py compare /tmp/before    # on the change

Run it from the checkout whose drake_vs is imported (the venv's editable install points at the
checkout it was made in: in another worktree set PYTHONPATH to it).  About a minute."""
import sys
from pathlib import Path

import numpy as np

from drake_vs.scenario import load_scenario, scenario_with, shipped_scenario_names
from drake_vs.simulation import simulate

VARIANTS = {
    "tutorial4pts__desired": ("tutorial4pts", {"controller.depth": "desired"}),
    "tutorial4pts__mean": ("tutorial4pts", {"controller.depth": "mean"}),
    "tutorial4pts__continuous": ("tutorial4pts", {"controller.period": 0.0}),
    "rot90z__damped": ("rot90z", {"controller.pseudo_inverse": "damped", "controller.damping": 0.01}),
    "puma_eye_in_hand__desired": ("puma_eye_in_hand", {"controller.depth": "desired", "simulation.duration": 2.0}),
    # the pose-based and partitioned laws (their compiled forms must not move them)
    "tutorial4pts__pbvs_true": ("tutorial4pts", {"controller.law": "pbvs", "controller.pose_source": "true"}),
    "tutorial4pts__pbvs_estimated": ("tutorial4pts", {"controller.law": "pbvs"}),
    "tutorial4pts__pbvs_target_true": ("tutorial4pts", {"controller.law": "pbvs", "controller.pose_source": "true",
                                                        "controller.pbvs_translation": "target_in_camera"}),
    "tutorial4pts__pbvs_exact_hold": ("tutorial4pts", {"controller.law": "pbvs", "controller.pose_source": "true",
                                                       "controller.discretization": "exact_hold"}),
    "tutorial4pts__hybrid_true": ("tutorial4pts", {"controller.law": "hybrid", "controller.pose_source": "true"}),
    "tutorial4pts__hybrid_estimated": ("tutorial4pts", {"controller.law": "hybrid"}),
    "tutorial4pts__hybrid_continuous": ("tutorial4pts", {"controller.law": "hybrid", "controller.period": 0.0,
                                                         "controller.pose_source": "true"}),
    "rot180z__hybrid_mean": ("rot180z", {"controller.law": "hybrid", "controller.depth": "mean",
                                         "controller.pose_source": "true"}),
    "tutorial4pts__partitioned": ("tutorial4pts", {"controller.law": "partitioned"}),
    "rot180z__partitioned": ("rot180z", {"controller.law": "partitioned"}),
    "puma_eye_in_hand__pbvs": ("puma_eye_in_hand", {"controller.law": "pbvs", "simulation.duration": 2.0}),
    "puma_eye_to_hand__hybrid": ("puma_eye_to_hand", {"controller.law": "hybrid", "simulation.duration": 2.0}),
}


def runs():
    for name in shipped_scenario_names():
        yield name, load_scenario(name)
    for key, (name, changes) in VARIANTS.items():
        yield key, scenario_with(load_scenario(name), **changes)


def columns(scenario):
    result = simulate(scenario)
    cols = {k: np.asarray(v, dtype=float) for k, v in result.log.columns().items()}
    cols["__steps"] = np.array([float(result.summary.integrator_steps)])
    cols["__verdict"] = np.array([f"{result.summary.verdict}: {result.summary.reason}"])
    return cols


def main(mode, folder):
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    worst = 0.0
    for key, scenario in runs():
        path = folder / f"{key}.npz"
        if mode == "compare" and not path.exists():
            print(f"{key}: new (no capture to compare with)", flush=True)
            continue
        cols = columns(scenario)
        if mode == "capture":
            np.savez(path, **cols)
            print(f"{key}: {len(cols['t'])} rows captured", flush=True)
            continue
        ref = dict(np.load(path))
        missing = sorted(set(ref) - set(cols))
        diffs = {}
        for name, values in ref.items():
            if name not in cols:
                continue
            if values.dtype.kind in "US":
                if str(values[0]) != str(cols[name][0]):
                    diffs[name] = f"{cols[name][0]!r} vs {values[0]!r}"
                continue
            if cols[name].shape != values.shape:
                diffs[name] = f"shape {cols[name].shape} vs {values.shape}"
                continue
            scale = max(1.0, float(np.nanmax(np.abs(values))) if values.size else 1.0)
            same_nan = np.array_equal(np.isnan(values), np.isnan(cols[name]))
            d = float(np.nanmax(np.abs(cols[name] - values))) / scale if values.size else 0.0
            if not same_nan:
                diffs[name] = "NaN pattern differs"
            elif d > 1e-12:
                diffs[name] = d
            worst = max(worst, d if isinstance(d, float) else 0.0)
        status = "identical to 1e-12" if not diffs and not missing else f"DIFFERS {diffs} missing {missing}"
        print(f"{key}: {status}", flush=True)
    if mode == "compare":
        print(f"worst relative difference {worst:.3e}")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in ("capture", "compare"):
        sys.exit("usage: exactness.py capture|compare DIR")
    main(sys.argv[1], sys.argv[2])
