"""Recorded demonstrations: the typed object and the CSV file format (docs/demonstrations.md).

A demonstration is what a fixed camera saw while a teacher moved the object: per frame, the
time (s), the pixel coordinates of the object's N features, and optionally the object's pose
in the camera frame (``X_CO``: ``p_CO`` in metres, ``R_CO`` as a theta-u vector in radians, the
columns of the project's ``log.csv``).

A file holds one demonstration, or several with a ``demo`` index column; columns may come in
any order::

    demo,t,u0,v0,u1,v1,...,p_CO_x,p_CO_y,p_CO_z,theta_u_CO_x,theta_u_CO_y,theta_u_CO_z

Every error names the file, the row (1-based as a spreadsheet shows it: the header is row 1)
and the column (its name and spreadsheet letter).
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DEMO_COLUMN = "demo"
TIME_COLUMN = "t"
POSITION_COLUMNS = ("p_CO_x", "p_CO_y", "p_CO_z")
ROTATION_COLUMNS = ("theta_u_CO_x", "theta_u_CO_y", "theta_u_CO_z")
POSE_COLUMNS = POSITION_COLUMNS + ROTATION_COLUMNS
#: The fewest frames a demonstration may have (the 3-point moving average needs three).
MIN_ROWS = 3
_FEATURE_COLUMN = re.compile(r"^([uv])(\d+)$")


class DemonstrationFileError(ValueError):
    """A demonstration file that cannot be read; names the file, row and column."""

    def __init__(self, message: str, file: str, row: int | None = None, column: str | None = None):
        super().__init__(message)
        self.file, self.row, self.column = file, row, column


@dataclass(frozen=True)
class Demonstration:
    """One demonstrated motion of the object, seen by a fixed camera.

    Attributes:
        t: (K,) increasing times (s).
        features: (K, N, 2) pixel coordinates ``(u, v)`` of the N features.
        p_CO: (K, 3) position of the object frame's origin in the camera frame (m), or None.
        theta_u_CO: (K, 3) theta-u vector of ``R_CO`` (rad), or None (given with ``p_CO``).
        source: where it came from (file and demo index), for messages.
    """

    t: np.ndarray
    features: np.ndarray
    p_CO: np.ndarray | None = None
    theta_u_CO: np.ndarray | None = None
    source: str = ""

    def __post_init__(self):
        K = len(self.t)
        if self.features.shape[0] != K or self.features.ndim != 3 or self.features.shape[2] != 2:
            raise ValueError(f"{self.source}: features must be (K, N, 2) with K = {K}, got {self.features.shape}")
        if (self.p_CO is None) != (self.theta_u_CO is None):
            raise ValueError(f"{self.source}: give both p_CO and theta_u_CO or neither")
        for name in ("p_CO", "theta_u_CO"):
            value = getattr(self, name)
            if value is not None and value.shape != (K, 3):
                raise ValueError(f"{self.source}: {name} must be ({K}, 3), got {value.shape}")

    @property
    def num_frames(self) -> int:
        return len(self.t)

    @property
    def num_points(self) -> int:
        return self.features.shape[1]

    @property
    def has_pose(self) -> bool:
        return self.p_CO is not None


def column_letter(index: int) -> str:
    """Spreadsheet letter of a 0-based column index: 0 -> A, 25 -> Z, 26 -> AA."""
    letters = ""
    index += 1
    while index:
        index, r = divmod(index - 1, 26)
        letters = chr(ord("A") + r) + letters
    return letters


# --------------------------------------------------------------------------- reading


def read_demonstrations(*paths: str | Path) -> list[Demonstration]:
    """Every demonstration in the given CSV files, in file order then demo-index order.

    All demonstrations must have the same number of features, and either all or none a pose.
    """
    if not paths:
        raise ValueError("read_demonstrations: give at least one file")
    demos: list[Demonstration] = []
    for path in paths:
        for demo in _read_file(Path(path)):
            if demos and demo.num_points != demos[0].num_points:
                raise DemonstrationFileError(
                    f"{demo.source}: {demo.num_points} features (u0..u{demo.num_points - 1}), but "
                    f"{demos[0].source} has {demos[0].num_points}; every demonstration needs the same features",
                    str(path))
            if demos and demo.has_pose != demos[0].has_pose:
                which, other = (demo, demos[0]) if not demo.has_pose else (demos[0], demo)
                raise DemonstrationFileError(
                    f"{which.source} has no pose columns but {other.source} has; give the pose for all "
                    f"demonstrations or for none", str(path))
            demos.append(demo)
    return demos


def _read_file(path: Path) -> list[Demonstration]:
    name = str(path)
    if not path.is_file():
        raise DemonstrationFileError(f"{name}: no such file", name)
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if not header or not any(h.strip() for h in header):
            raise DemonstrationFileError(f"{name}: row 1: empty file, expected a header row "
                                         f"'demo,t,u0,v0,...'", name, 1)
        columns = _parse_header([h.strip() for h in header], name)
        rows, line_numbers = [], []
        for fields in reader:
            if not fields or all(not x.strip() for x in fields):
                continue
            if len(fields) != len(header):
                raise DemonstrationFileError(
                    f"{name}: row {reader.line_num}: {len(fields)} fields, but the header (row 1) has "
                    f"{len(header)}", name, reader.line_num)
            rows.append(fields)
            line_numbers.append(reader.line_num)
    if not rows:
        raise DemonstrationFileError(f"{name}: no data rows after the header; need at least {MIN_ROWS}", name, 2)
    table = _parse_numbers(rows, line_numbers, [h.strip() for h in header], name)
    return _split_demonstrations(table, line_numbers, columns, name)


@dataclass(frozen=True)
class _Columns:
    names: list[str]
    demo: int | None
    time: int
    u: list[int]
    v: list[int]
    pose: list[int] | None


def _parse_header(names: list[str], file: str) -> _Columns:
    where = {}
    for i, n in enumerate(names):
        if n in where:
            raise DemonstrationFileError(
                f"{file}: row 1, column {column_letter(i)}: column '{n}' appears twice "
                f"(also column {column_letter(where[n])})", file, 1, n)
        known = n in (DEMO_COLUMN, TIME_COLUMN) or n in POSE_COLUMNS or _FEATURE_COLUMN.match(n)
        if not known:
            raise DemonstrationFileError(
                f"{file}: row 1, column {column_letter(i)}: unknown column '{n}'; expected "
                f"'{DEMO_COLUMN}', '{TIME_COLUMN}', u<i>, v<i>, {', '.join(POSE_COLUMNS)}", file, 1, n)
        where[n] = i
    if TIME_COLUMN not in where:
        raise DemonstrationFileError(f"{file}: row 1: missing column '{TIME_COLUMN}' (time in seconds)",
                                     file, 1, TIME_COLUMN)
    indices = sorted({int(m.group(2)) for n in names if (m := _FEATURE_COLUMN.match(n))})
    if not indices:
        raise DemonstrationFileError(f"{file}: row 1: no feature columns; expected u0,v0,u1,v1,...", file, 1)
    count = indices[-1] + 1
    for i in range(count):
        for axis in "uv":
            if f"{axis}{i}" not in where:
                raise DemonstrationFileError(
                    f"{file}: row 1: missing column '{axis}{i}' (features u0..u{count - 1}, v0..v{count - 1} "
                    f"must all be present)", file, 1, f"{axis}{i}")
    given_pose = [c for c in POSE_COLUMNS if c in where]
    if given_pose and len(given_pose) != len(POSE_COLUMNS):
        missing = [c for c in POSE_COLUMNS if c not in where]
        raise DemonstrationFileError(
            f"{file}: row 1: missing pose column(s) {', '.join(missing)}; give all six pose columns or none",
            file, 1, missing[0])
    return _Columns(
        names=names,
        demo=where.get(DEMO_COLUMN),
        time=where[TIME_COLUMN],
        u=[where[f"u{i}"] for i in range(count)],
        v=[where[f"v{i}"] for i in range(count)],
        pose=[where[c] for c in POSE_COLUMNS] if given_pose else None,
    )


def _parse_numbers(rows, line_numbers, names, file) -> np.ndarray:
    try:
        table = np.array(rows, dtype=float)
    except ValueError:
        table = None
    if table is not None and np.isfinite(table).all():
        return table
    # Slow path, only to name the offending cell.
    for fields, line in zip(rows, line_numbers):
        for j, text in enumerate(fields):
            try:
                value = float(text)
            except ValueError:
                raise DemonstrationFileError(
                    f"{file}: row {line}, column '{names[j]}' ({column_letter(j)}): {text.strip()!r} is not a number",
                    file, line, names[j]) from None
            if not math.isfinite(value):
                raise DemonstrationFileError(
                    f"{file}: row {line}, column '{names[j]}' ({column_letter(j)}): {text.strip()} is not a finite number",
                    file, line, names[j])
    raise AssertionError("unreachable")


def _split_demonstrations(table, line_numbers, columns: _Columns, file) -> list[Demonstration]:
    lines = np.asarray(line_numbers)
    if columns.demo is None:
        groups = [(None, np.arange(len(table)))]
    else:
        groups = _demo_groups(table[:, columns.demo], lines, columns, file)
    demos = []
    for index, rows in groups:
        label = f"{file}" if index is None else f"{file} demo {index}"
        if len(rows) < MIN_ROWS:
            which = "the demonstration" if index is None else f"demonstration {index}"
            raise DemonstrationFileError(
                f"{file}: row {lines[rows[-1]]}: {which} has {len(rows)} row(s) (rows {lines[rows[0]]}-"
                f"{lines[rows[-1]]}); a demonstration needs at least {MIN_ROWS}", file, int(lines[rows[-1]]))
        t = table[rows, columns.time]
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            k = bad[0] + 1
            j = columns.time
            raise DemonstrationFileError(
                f"{file}: row {lines[rows[k]]}, column '{TIME_COLUMN}' ({column_letter(j)}): t = {t[k]:g} s is not "
                f"after the previous row's t = {t[k - 1]:g} s ({label}); time must increase",
                file, int(lines[rows[k]]), TIME_COLUMN)
        features = np.stack([table[np.ix_(rows, columns.u)], table[np.ix_(rows, columns.v)]], axis=-1)
        p_CO = theta_u = None
        if columns.pose is not None:
            pose = table[np.ix_(rows, columns.pose)]
            p_CO, theta_u = pose[:, :3], pose[:, 3:]
        demos.append(Demonstration(t=t, features=features, p_CO=p_CO, theta_u_CO=theta_u, source=label))
    return demos


def _demo_groups(index_column, lines, columns: _Columns, file):
    j = columns.demo
    for value, line in zip(index_column, lines):
        if value != int(value) or value < 0:
            raise DemonstrationFileError(
                f"{file}: row {line}, column '{DEMO_COLUMN}' ({column_letter(j)}): {value:g} is not a demonstration "
                f"index (a non-negative integer)", file, int(line), DEMO_COLUMN)
    starts = np.flatnonzero(np.r_[True, np.diff(index_column) != 0])
    seen = {}
    groups = []
    for a, b in zip(starts, np.r_[starts[1:], len(index_column)]):
        index = int(index_column[a])
        if index in seen:
            raise DemonstrationFileError(
                f"{file}: row {lines[a]}, column '{DEMO_COLUMN}' ({column_letter(j)}): demonstration {index} "
                f"resumes after other rows (it ended at row {seen[index]}); keep each demonstration's rows together",
                file, int(lines[a]), DEMO_COLUMN)
        seen[index] = int(lines[b - 1])
        groups.append((index, np.arange(a, b)))
    return sorted(groups, key=lambda g: g[0])


# --------------------------------------------------------------------------- writing


def demonstration_columns(num_points: int, with_pose: bool, with_demo: bool = True) -> list[str]:
    """The header the writer uses: ``demo, t, u0, v0, ..., [pose columns]``."""
    names = [DEMO_COLUMN] if with_demo else []
    names.append(TIME_COLUMN)
    for i in range(num_points):
        names += [f"u{i}", f"v{i}"]
    return names + (list(POSE_COLUMNS) if with_pose else [])


def write_demonstrations(path: str | Path, demonstrations: list[Demonstration]) -> Path:
    """Write demonstrations to one CSV file with a ``demo`` column (index = list position)."""
    if not demonstrations:
        raise ValueError("write_demonstrations: nothing to write")
    n = demonstrations[0].num_points
    with_pose = all(d.has_pose for d in demonstrations)
    blocks = []
    for index, d in enumerate(demonstrations):
        if d.num_points != n:
            raise ValueError(f"write_demonstrations: demonstration {index} has {d.num_points} features, the first {n}")
        parts = [np.full((d.num_frames, 1), float(index)), d.t[:, None], d.features.reshape(d.num_frames, -1)]
        if with_pose:
            parts += [d.p_CO, d.theta_u_CO]
        blocks.append(np.hstack(parts))
    table = np.vstack(blocks)
    path = Path(path)
    header = ",".join(demonstration_columns(n, with_pose))
    fmt = ["%d"] + ["%.17g"] * (table.shape[1] - 1)
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt=fmt)
    return path
