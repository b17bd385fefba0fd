"""Reading a scenario file's text safely, before any schema is applied.

* The file must be readable UTF-8 text (a Latin-1 byte, UTF-16 or a binary file is an error
  naming the line and column of the first bad byte) and not empty.
* The YAML must not repeat a key in a mapping (PyYAML keeps the last one silently; a repeated
  ``gain`` or a second ``controller:`` section would be a silent surprise): the error names the
  key and both lines.
* Aliases must not expand to a huge document (a "YAML bomb": nested ``&a [*b, *b, ...]``
  anchors expand exponentially); the expanded size is counted on the composed node graph, which
  shares aliased nodes, so counting costs nothing.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from drake_vs.scenario.errors import ScenarioError

#: Largest number of YAML values a scenario may expand to (aliases counted as often as used).
MAX_EXPANDED_VALUES = 100_000
#: Largest scenario file read (bytes).
MAX_FILE_BYTES = 10_000_000


def short_repr(value, limit: int = 120) -> str:
    """``repr(value)`` cut to ``limit`` characters (error messages stay one readable line)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 15] + f"... ({len(text)} chars)"


def read_scenario_text(path: Path) -> str:
    """The UTF-8 text of a scenario file, or a ScenarioError saying why it cannot be read."""
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(f"{path}: is {size} bytes; a scenario file is at most {MAX_FILE_BYTES} bytes")
        data = path.read_bytes()
    except PermissionError:
        raise ScenarioError(f"{path}: cannot be read (permission denied)") from None
    except IsADirectoryError:
        raise ScenarioError(f"{path}: is a folder, not a scenario file") from None
    except OSError as error:
        raise ScenarioError(f"{path}: cannot be read ({error.strerror or error})") from None
    return decode_scenario_bytes(data, str(path))


def decode_scenario_bytes(data: bytes, source: str) -> str:
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ScenarioError(f"{source}: is UTF-16 text; save it as UTF-8")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data[: error.start].count(b"\n") + 1
        column = error.start - (data.rfind(b"\n", 0, error.start) + 1) + 1
        raise ScenarioError(f"{source}: line {line}, column {column}: byte 0x{data[error.start]:02x} is not UTF-8 "
                            "text (save the file as UTF-8)") from None
    if "\x00" in text:
        raise ScenarioError(f"{source}: holds a NUL character: a binary file, not YAML text")
    if not text.strip():
        raise ScenarioError(f"{source}: is empty (a scenario gives at least target.points and poses)")
    return text


#: libyaml's parser where PyYAML has it (about 10x faster than the pure-Python one; the same
#: nodes and line marks): the structure check is one of the three parses of a scenario file.
_STRUCTURE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def check_yaml_structure(text: str, source: str) -> None:
    """No repeated keys, no alias bomb; syntax errors are the caller's (yaml_load_data's)."""
    try:
        root = yaml.compose(text, Loader=_STRUCTURE_LOADER)
    except yaml.YAMLError:
        return  # reported with the parser's own message by the caller
    if root is None:
        return
    sizes: dict[int, int] = {}
    try:
        expanded = _expanded_size(root, sizes, depth=0)
    except RecursionError:
        raise ScenarioError(f"{source}: the YAML nests too deep") from None
    if expanded > MAX_EXPANDED_VALUES:
        raise ScenarioError(f"{source}: its YAML aliases expand to more than {MAX_EXPANDED_VALUES} values "
                            "(a scenario is a few hundred)")
    _check_duplicates(root, source, "", set())


def _expanded_size(node, sizes: dict[int, int], depth: int) -> int:
    if id(node) in sizes:
        return sizes[id(node)]
    if depth > 100:
        raise RecursionError
    if isinstance(node, yaml.MappingNode):
        size = 1 + sum(_expanded_size(k, sizes, depth + 1) + _expanded_size(v, sizes, depth + 1) for k, v in node.value)
    elif isinstance(node, yaml.SequenceNode):
        size = 1 + sum(_expanded_size(v, sizes, depth + 1) for v in node.value)
    else:
        size = 1
    sizes[id(node)] = min(size, 10 * MAX_EXPANDED_VALUES)
    return sizes[id(node)]


def _check_duplicates(node, source: str, path: str, seen: set[int]) -> None:
    if id(node) in seen:  # an aliased node: checked where it was defined
        return
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        lines: dict[str, int] = {}
        for key, value in node.value:
            name = key.value if isinstance(key, yaml.ScalarNode) else None
            if name is not None:
                if name in lines:
                    where = f"{path}{name}"
                    raise ScenarioError(f"{source}: line {key.start_mark.line + 1}: key '{where}' is given twice "
                                        f"(first at line {lines[name]}); give each key once")
                lines[name] = key.start_mark.line + 1
            _check_duplicates(value, source, f"{path}{name}." if name is not None else path, seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, value in enumerate(node.value):
            _check_duplicates(value, source, f"{path[:-1]}[{i}]." if path else f"[{i}].", seen)
