"""What ``drake-vs sweep`` writes beside the results table: ``sweep.json`` (the summary) and
``sweep.png`` (the outcome over the first two swept parameters)."""

from __future__ import annotations

import math
from pathlib import Path

from drake_vs.strict_json import write_json

#: Colours of the verdicts in sweep plots (the region plot's, plus ``error``).
VERDICT_COLORS = {
    "converged": "#2ca02c", "diverged": "#8c564b", "local_minimum": "#9467bd", "singular": "#e377c2",
    "features_lost": "#ff7f0e", "limit_reached": "#7f7f7f", "time_out": "#bcbd22", "error": "#000000",
    "interrupted": "#17becf",
}


def _number(value):
    return value if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def sweep_summary(spec, outcome) -> dict:
    """The summary: the spec, where it ran, counts by verdict, and for each swept field the
    converged fraction per value (grid fields)."""
    records = outcome.records
    converged = [r for r in records if r["verdict"] == "converged"]
    per_value = {}
    for name, values in spec.grid.items():
        rows = {}
        for value in values:
            sel = [r for r in records if r.get(f"param.{name}") == value]
            rows[str(value)] = {"runs": len(sel), "converged": sum(r["verdict"] == "converged" for r in sel)}
        per_value[name] = rows
    times = [r["final_time"] for r in converged if _number(r["final_time"]) is not None]
    return {
        "spec": spec.source,
        "scenario": spec.scenario.name,
        "description": spec.description,
        "swept": spec.swept,
        "overrides": {k: str(v) for k, v in spec.overrides.items()},
        "random": {"samples": spec.samples, "seed": spec.seed,
                   "parameters": {k: list(v) for k, v in spec.distributions.items()}} if spec.distributions else None,
        "runs": len(records),
        "executed_now": outcome.executed,
        "resumed_from_table": outcome.skipped,
        "executor": outcome.executor,
        "wall_time_s": outcome.wall_time,
        "runs_per_second": outcome.runs_per_second,
        "counts": outcome.counts(),
        "fraction_converged": len(converged) / max(len(records), 1),
        "mean_time_to_converge_s": sum(times) / len(times) if times else None,
        "errors": [{"key": r["key"], "error": r["error"]} for r in records if r.get("error")][:20],
        "converged_per_value": per_value,
        "table": str(outcome.table) if outcome.table is not None else None,
    }


def write_sweep_json(spec, outcome, path: Path) -> Path:
    write_json(path, sweep_summary(spec, outcome))
    return path


def _spread(x, y):
    """Runs that share a point (draws of other fields at one grid point) side by side along x."""
    xs = [v for v in x if v is not None and math.isfinite(v)]
    width = 0.012 * ((max(xs) - min(xs)) if len(xs) > 1 and max(xs) > min(xs) else 1.0)
    groups: dict = {}
    for i, point in enumerate(zip(x, y)):
        groups.setdefault(point, []).append(i)
    x = list(x)
    for members in groups.values():
        for k, i in enumerate(members):
            x[i] = x[i] + (k - (len(members) - 1) / 2) * width
    return x, y


def plot_sweep(spec, outcome, path: Path) -> Path:
    """First two swept fields as axes, one dot per run coloured by verdict; with one swept field,
    the final error ``||s - s*||`` against it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = spec.swept
    records = outcome.records
    fig, ax = plt.subplots(figsize=(8.5, 5))

    def axis_values(name):
        values = [r.get(f"param.{name}") for r in records]
        if all(_number(v) is not None for v in values):
            return values, None
        labels = list(dict.fromkeys(str(v) for v in values))
        return [labels.index(str(v)) for v in values], labels

    x, xlabels = axis_values(names[0])
    if len(names) >= 2:
        y, ylabels = axis_values(names[1])
        ax.set_ylabel(names[1])
    else:
        y = [max(r["final_error_norm"], 1e-16) if _number(r["final_error_norm"]) is not None
             and math.isfinite(r["final_error_norm"]) else float("nan") for r in records]
        ylabels = None
        ax.set_yscale("log")
        ax.set_ylabel("final ||s - s*||")
    x, y = _spread(x, y)
    for verdict, colour in VERDICT_COLORS.items():
        sel = [i for i, r in enumerate(records) if r["verdict"] == verdict]
        if sel:
            ax.scatter([x[i] for i in sel], [y[i] for i in sel], c=colour, s=36, label=f"{verdict} ({len(sel)})",
                       edgecolors="none", alpha=0.85)
    if xlabels:
        ax.set_xticks(range(len(xlabels)), xlabels)
    if ylabels:
        ax.set_yticks(range(len(ylabels)), ylabels)
    ax.set_xlabel(names[0])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title(f"{spec.scenario.name}: {len(records)} runs, "
                 f"{100 * sum(r['verdict'] == 'converged' for r in records) / max(len(records), 1):.0f}% converged")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
