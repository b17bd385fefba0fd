"""drake_vs: visual servoing simulated, analysed and tested as Drake systems diagrams.

Quick use::

    from drake_vs import load_scenario, simulate
    result = simulate(load_scenario("tutorial4pts"))
    result.summary.converged, result.log.error_norm[-1]
"""

from drake_vs._lazy import lazy_exports

# The names below are imported on first use (PEP 562), so that ``import drake_vs.<module>``
# does not pay for the scenario schema, the loops and the simulation (start-up time).
_EXPORTS = {
    "Scenario": "drake_vs.scenario", "ScenarioError": "drake_vs.scenario", "load_scenario": "drake_vs.scenario",
    "scenario_with": "drake_vs.scenario", "SimulationResult": "drake_vs.simulation",
    "simulate": "drake_vs.simulation", "Verdict": "drake_vs.verdicts",
}


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)


__all__ = ["Scenario", "ScenarioError", "SimulationResult", "Verdict", "load_scenario", "scenario_with", "simulate"]
__version__ = "0.1.0"
