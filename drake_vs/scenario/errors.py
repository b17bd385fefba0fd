"""Scenario errors: every message names the file, the dotted field and the value."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NoReturn


class ScenarioError(ValueError):
    """A scenario that cannot be loaded or run; the message names file, field and value."""


@dataclass(frozen=True)
class Where:
    """Where a value lives: the scenario's source (a file path or ``<python>``) and the dotted
    path of the field (``controller.gain``)."""

    source: str
    path: str = ""

    def field(self, name: str) -> "Where":
        return Where(self.source, f"{self.path}.{name}" if self.path else name)

    def fail(self, message: str) -> NoReturn:
        raise ScenarioError(f"{self.source}: {self.path}: {message}" if self.path else f"{self.source}: {message}")
