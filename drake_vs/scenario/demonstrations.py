"""``demonstrations``: what a planning scenario learns from (issue 10, seed 001 section 6.4):
recorded files, or synthetic demonstrations generated in the scenario's own work cell."""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass, field
from pathlib import Path

from drake_vs.planning.synthetic_config import (
    SyntheticDemonstrationError,
    SyntheticDemonstrationsConfig,
    validate_synthetic_config,
)
from drake_vs.scenario.errors import Where


def scenario_folder(source: str) -> Path:
    """The folder relative paths of a scenario are taken from: its file's, or the working
    directory for a scenario that is not a file (given as text, or built in Python)."""
    path = Path(source)
    return path.parent if path.is_file() else Path.cwd()


@dataclass
class DemonstrationsConfig:
    """Either ``files`` (demonstration CSV files, docs/demonstrations.md; a relative path is taken
    from the scenario file's folder) or ``synthetic`` (the generator's fields,
    :class:`~drake_vs.planning.SyntheticDemonstrationsConfig`, without ``points``: the object's
    points are ``target.points``), not both."""

    files: list[str] = field(default_factory=list)
    synthetic: SyntheticDemonstrationsConfig | None = None

    def paths(self, source: str) -> list[Path]:
        """The files' paths (``source``: the scenario's file, see :func:`scenario_folder`)."""
        folder = scenario_folder(source)
        return [Path(f) if Path(f).is_absolute() else folder / f for f in self.files]

    def validate(self, where: Where) -> None:
        if bool(self.files) == (self.synthetic is not None):
            where.fail("give either files (demonstration CSV files) or synthetic (generated ones), "
                       f"{'not both' if self.files else 'got neither'}")
        for i, path in enumerate(self.paths(where.source)):
            if not path.is_file():
                where.field(f"files[{i}]").fail(f"no such file {path} (relative paths are taken from the "
                                                f"scenario file's folder)")
        if self.synthetic is None:
            return
        synthetic = where.field("synthetic")
        if self.synthetic.points is not None:
            synthetic.field("points").fail("the object's points are target.points in a scenario; remove this field")
        try:
            validate_synthetic_config(self.synthetic)
        except SyntheticDemonstrationError as error:
            synthetic.field(error.field).fail(error.message)
