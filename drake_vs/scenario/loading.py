"""Reading scenarios: YAML text to a validated :class:`Scenario`, with errors that name the
file, the dotted field and the value; shipped scenarios by name; copies with changed fields.

``yaml_load_typed`` does the conversion.  Before it, the raw YAML is walked against the
schema (our dataclasses and Drake's own config structs, such as ``SimulatorConfig``) so that an
unknown key or a wrong type is reported under its dotted field (Drake's messages name neither).
After it, every number is checked finite and each section validates its values.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import functools
import types
import typing
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_dump_typed, yaml_load_data, yaml_load_typed

from drake_vs.scenario.errors import ScenarioError
from drake_vs.scenario.schema import Scenario
from drake_vs.scenario.yaml_text import check_yaml_structure, read_scenario_text, short_repr

# --------------------------------------------------------------------------- shipped files


def shipped_scenario_names() -> list[str]:
    """Names of the scenarios shipped in ``drake_vs/scenarios``."""
    folder = resources.files("drake_vs") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def shipped_scenario_path(name: str) -> Path:
    return Path(str(resources.files("drake_vs") / "scenarios" / f"{name}.yaml"))


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """A file path, or the path of a shipped scenario given by name."""
    name = str(name_or_path)
    shown = short_repr(name)[1:-1]
    if "\x00" in name:
        raise ScenarioError(f"'{shown}': a file name cannot hold a NUL character")
    path = Path(name)
    try:
        if path.is_file():
            return path
        if path.exists():
            raise ScenarioError(f"{shown}: is a folder, not a scenario file")
        if path.suffix == "" and shipped_scenario_path(name).is_file():
            return shipped_scenario_path(name)
    except OSError as error:  # e.g. a name longer than the file system allows
        raise ScenarioError(f"'{shown}': not a usable file name ({error.strerror or error})") from None
    raise ScenarioError(f"no scenario file or shipped scenario named '{shown}'; shipped: "
                        f"{', '.join(shipped_scenario_names())}")


# --------------------------------------------------------------------------- loading


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario file (or a shipped scenario by name)."""
    path = resolve_scenario_path(name_or_path)
    return scenario_from_yaml(read_scenario_text(path), source=str(path))


def scenario_from_yaml(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario YAML text; ``source`` names it in error messages."""
    if not isinstance(text, str):
        raise ScenarioError(f"{source}: scenario text must be a str, got {type(text).__name__}")
    if not text.strip():
        raise ScenarioError(f"{source}: is empty (a scenario gives at least target.points and poses)")
    check_yaml_structure(text, source)
    try:
        raw = yaml_load_data(text)
    except Exception as exc:  # malformed YAML
        raise ScenarioError(f"{source}: not valid YAML: {exc}") from exc
    if raw is None:
        raise ScenarioError(f"{source}: is empty (only comments; a scenario gives at least target.points and poses)")
    if not isinstance(raw, dict):
        raise ScenarioError(f"{source}: a scenario is a mapping of sections, got {type(raw).__name__}")
    check_keys(raw, Scenario, source, "")
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except (RuntimeError, ValueError, TypeError) as exc:
        raise ScenarioError(f"{source}: {exc}") from exc
    scenario.source = source
    check_finite(scenario, source)
    scenario.validate()
    return scenario


def scenario_to_yaml(scenario: Scenario) -> str:
    """YAML text of a scenario that :func:`scenario_from_yaml` loads back (e.g. to hand a
    scenario to another process: the pydrake schema types do not pickle)."""
    text = yaml_dump_typed(scenario)
    return "\n".join(line for line in text.splitlines() if not line.startswith("source:")) + "\n"


def scenario_with(scenario: Scenario, **changes) -> Scenario:
    """A copy with dotted-path fields replaced, e.g.
    ``scenario_with(s, **{"controller.depth": "mean", "controller.period": 0.0})``.

    The copy is validated exactly as a loaded file is: an unknown field, a value of the wrong
    type (text for a number, a number for a list), NaN or inf, or a value outside the field's
    range is a :class:`ScenarioError` naming the dotted field."""
    source = scenario.source or "<scenario>"
    new = copy.deepcopy(scenario)
    for dotted, value in changes.items():
        obj, walked = new, ""
        *parents, last = dotted.split(".")
        for name in parents:
            if obj is None:
                raise ScenarioError(f"{source}: {dotted}: this scenario has no '{walked[:-1]}' section")
            if name not in schema_fields(type(obj)):
                raise ScenarioError(f"{source}: unknown field '{dotted}' (no '{walked}{name}')")
            obj, walked = getattr(obj, name), f"{walked}{name}."
        if obj is None:
            raise ScenarioError(f"{source}: {dotted}: this scenario has no '{walked[:-1]}' section")
        fields = schema_fields(type(obj))
        if last not in fields:
            close = difflib.get_close_matches(last, list(fields), n=1)
            hint = f"; did you mean '{walked}{close[0]}'?" if close else ""
            raise ScenarioError(f"{source}: unknown field '{dotted}'{hint}")
        setattr(obj, last, _api_value(value, fields[last], source, dotted))
    check_finite(new, source)
    new.validate()
    return new


def _api_value(value, hint, source: str, where: str):
    """A value given through the Python API, checked against the field's type as the loader
    checks YAML (text is not a number here: YAML's ``1e-6`` string quirk does not apply), with
    ints widened to floats for float fields."""
    section = _schema_of(hint)
    if _is_transform_hint(hint):
        from pydrake.math import RigidTransform

        if isinstance(value, RigidTransform):
            return Transform(value)
        if not isinstance(value, Transform) and not (value is None and type(None) in typing.get_args(hint)):
            raise ScenarioError(f"{source}: {where}: expected a pose (pydrake.schema.Transform or RigidTransform), "
                                f"got {short_repr(value)}")
        return value
    if section is not None:
        if not isinstance(value, section) and not (value is None and type(None) in typing.get_args(hint)):
            raise ScenarioError(f"{source}: {where}: expected a {section.__name__} section, got {short_repr(value)}")
        return value  # its own validate() checks it
    if isinstance(value, str) and _number_hint(hint):
        raise ScenarioError(f"{source}: {where}: expected a number, got {short_repr(value)}")
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, tuple):
        value = list(value)
    elif isinstance(value, np.generic):
        value = value.item()
    check_value_type(value, hint, source, where)
    return float(value) if _number_hint(hint) and isinstance(value, int) else value


def _number_hint(hint) -> bool:
    return hint is float or float in typing.get_args(hint) and typing.get_origin(hint) is not list


def _is_transform_hint(hint) -> bool:
    return hint is Transform or Transform in typing.get_args(hint)


# --------------------------------------------------------------------------- schema walk


def schema_fields(schema) -> dict[str, object]:
    """``{field name: type}`` of a dataclass (its YAML fields) or of a Drake config struct
    (its ``__fields__``).  Memoized per class (resolving the string annotations was most of a
    ``scenario_with``'s cost); callers only read the dict."""
    return _schema_fields(schema)


@functools.lru_cache(maxsize=None)
def _schema_fields(schema) -> dict[str, object]:
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dataclasses.fields(schema) if f.metadata.get("yaml", True)}
    return {f.name: f.type for f in schema.__fields__}


def _schema_of(hint):
    """The dataclass or Drake struct a field holds (``X | None`` included), or None.  A pose
    (``Transform``) is a leaf: it has its own checks."""
    for candidate in (hint, *typing.get_args(hint)):
        if candidate is Transform:
            return None
        if isinstance(candidate, type) and (dataclasses.is_dataclass(candidate) or hasattr(candidate, "__fields__")):
            return candidate
    return None


def check_keys(raw: dict, schema, source: str, path: str) -> None:
    """Reject unknown keys anywhere in the schema, naming the dotted path; check each leaf's type."""
    fields = schema_fields(schema)
    for key, value in raw.items():
        if key == "_tag":
            continue
        where = f"{path}{key}"
        if key not in fields:
            close = difflib.get_close_matches(str(key), list(fields), n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise ScenarioError(
                f"{source}: unknown key '{where}'{hint} (known keys{' of ' + path[:-1] if path else ''}: "
                f"{', '.join(fields)})"
            )
        sub = _schema_of(fields[key])
        if sub is not None and isinstance(value, dict):
            check_keys(value, sub, source, where + ".")
        elif sub is not None and value is not None and not isinstance(value, dict):
            raise ScenarioError(f"{source}: '{where}' must be a mapping of fields, got {short_repr(value)}")
        else:
            check_value_type(value, fields[key], source, where)


def _is_number(value) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float)):
        return True
    if isinstance(value, str):  # YAML 1.1 reads 1e-6 (no dot) as a string; Drake converts it
        try:
            float(value)
            return True
        except ValueError:
            return False
    return False


def check_value_type(value, hint, source: str, where: str) -> None:
    """Type errors that name the dotted field (yaml_load_typed's messages do not)."""
    args = typing.get_args(hint)
    if value is None:
        if type(None) in args or hint is type(None):
            return
        raise ScenarioError(f"{source}: {where}: a value is required, got nothing")
    options = [a for a in args if a is not type(None)] if typing.get_origin(hint) in (typing.Union, types.UnionType) else []
    if len(options) > 1:  # e.g. ``list[float] | int``: any one of them
        for option in options:
            try:
                check_value_type(value, option, source, where)
                return
            except ScenarioError:
                pass
        raise ScenarioError(f"{source}: {where}: expected {' or '.join(_type_name(o) for o in options)}, got "
                            f"{short_repr(value)}")
    base = next((a for a in args if a is not type(None)), hint) if args and typing.get_origin(hint) is not list else hint
    if base is Transform:
        _check_transform(value, source, where)
    elif base is float:
        if not _is_number(value):
            raise ScenarioError(f"{source}: {where}: expected a number, got {short_repr(value)}")
    elif base is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{source}: {where}: expected a whole number, got {short_repr(value)}")
    elif base is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{source}: {where}: expected true or false, got {short_repr(value)}")
    elif base is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{source}: {where}: expected text, got {short_repr(value)}")
    elif typing.get_origin(base) is list:
        if not isinstance(value, list):
            raise ScenarioError(f"{source}: {where}: expected a list, got {short_repr(value)}")
        (item,) = typing.get_args(base)
        for i, element in enumerate(value):
            check_value_type(element, item, source, f"{where}[{i}]")


def _type_name(hint) -> str:
    if typing.get_origin(hint) is list:
        return "a list"
    return {float: "a number", int: "a whole number", bool: "true or false", str: "text"}.get(hint, str(hint))


def _finite_numbers(values) -> bool:
    return all(_is_number(x) and np.isfinite(float(x)) for x in values)


def _check_transform(value, source: str, where: str) -> None:
    if not isinstance(value, dict):
        raise ScenarioError(f"{source}: {where}: a pose is a mapping with translation and rotation, got {short_repr(value)}")
    unknown = set(value) - {"translation", "rotation", "base_frame", "_tag"}
    if unknown:
        raise ScenarioError(f"{source}: {where}: unknown key(s) {sorted(unknown)} (a pose has translation, rotation)")
    translation = value.get("translation", [0, 0, 0])
    if not (isinstance(translation, list) and len(translation) == 3 and _finite_numbers(translation)):
        raise ScenarioError(f"{source}: {where}.translation: expected 3 finite numbers (m), got {short_repr(translation)}")
    rotation = value.get("rotation", {})
    if not isinstance(rotation, dict):
        raise ScenarioError(f"{source}: {where}.rotation: expected !Rpy {{deg: [r, p, y]}} or "
                            f"!AngleAxis {{angle_deg: a, axis: [x, y, z]}}, got {short_repr(rotation)}")
    tag = rotation.get("_tag")
    if tag == "!Rpy":
        deg = rotation.get("deg")
        if not (isinstance(deg, list) and len(deg) == 3 and _finite_numbers(deg)):
            raise ScenarioError(f"{source}: {where}.rotation: !Rpy needs deg: [roll, pitch, yaw] (3 finite numbers), "
                                f"got {short_repr(deg)}")
    elif tag == "!AngleAxis":
        angle, axis = rotation.get("angle_deg"), rotation.get("axis")
        if not _finite_numbers([angle]):
            raise ScenarioError(f"{source}: {where}.rotation.angle_deg: expected a finite number, got {short_repr(angle)}")
        if not (isinstance(axis, list) and len(axis) == 3 and _finite_numbers(axis)):
            raise ScenarioError(f"{source}: {where}.rotation.axis: expected 3 finite numbers, got {short_repr(axis)}")
        if np.linalg.norm([float(x) for x in axis]) < 1e-12:
            raise ScenarioError(f"{source}: {where}.rotation.axis: has zero length, so it names no rotation axis")
    elif tag not in (None, "!Identity") or (tag is None and set(rotation) - {"_tag"}):
        raise ScenarioError(f"{source}: {where}.rotation: expected !Rpy {{deg: [...]}} or !AngleAxis {{...}}, got "
                            f"{short_repr(rotation)}")


def check_finite(obj, source: str, path: str = "") -> None:
    """Every number in the loaded scenario is finite (NaN and inf are errors naming the field)."""
    for name in schema_fields(type(obj)):
        value = getattr(obj, name)
        where = f"{path}{name}"
        if _schema_of(type(value)) is not None:
            check_finite(value, source, where + ".")
        elif isinstance(value, float) and not np.isfinite(value):
            raise ScenarioError(f"{source}: {where}: must be a finite number, got {value}")
        elif isinstance(value, list):
            flat = np.asarray([x for row in value for x in (row if isinstance(row, list) else [row])
                               if isinstance(x, (int, float))], dtype=float)
            if flat.size and not np.all(np.isfinite(flat)):
                raise ScenarioError(f"{source}: {where}: every entry must be finite, got {value}")
