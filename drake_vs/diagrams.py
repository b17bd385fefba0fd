"""The exported graphs in ``diagrams/``: one DOT (and SVG/PNG) per shipped scenario.

``drake-vs diagrams`` regenerates them; ``tests/test_diagrams.py`` checks that the DOT files
in the repository match the code.
"""

from __future__ import annotations

from pathlib import Path

from drake_vs.graph import export_graph, normalized_graphviz
from drake_vs.loops import build_loop
from drake_vs.scenario import load_scenario, shipped_scenario_names


def shipped_diagrams() -> dict[str, object]:
    """Scenario name -> built Diagram, for every shipped scenario."""
    return {name: build_loop(load_scenario(name)).diagram for name in shipped_scenario_names()}


def regenerate_diagrams(out: Path) -> list[Path]:
    written = []
    for name, diagram in shipped_diagrams().items():
        written += export_graph(diagram, Path(out) / name)
    return written


def expected_dot_texts() -> dict[str, str]:
    return {name: normalized_graphviz(diagram) for name, diagram in shipped_diagrams().items()}
