"""drake_vs: visual servoing simulated, analysed and tested as Drake systems diagrams.

Quick use::

    from drake_vs import load_scenario, simulate
    result = simulate(load_scenario("tutorial4pts"))
    result.summary.converged, result.log.error_norm[-1]
"""

import importlib

# The names below are imported on first use (PEP 562), so that ``import drake_vs.<module>``
# does not pay for the scenario schema, the loops and the simulation (start-up time).
_EXPORTS = {
    "Scenario": "drake_vs.scenario", "ScenarioError": "drake_vs.scenario", "load_scenario": "drake_vs.scenario",
    "scenario_with": "drake_vs.scenario", "SimulationResult": "drake_vs.simulation",
    "simulate": "drake_vs.simulation", "Verdict": "drake_vs.verdicts",
}


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'drake_vs' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))


__all__ = ["Scenario", "ScenarioError", "SimulationResult", "Verdict", "load_scenario", "scenario_with", "simulate"]
__version__ = "0.1.0"
