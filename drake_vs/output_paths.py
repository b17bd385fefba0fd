"""Where results go: folders the CLI may write, and file names made from scenario names.

A scenario's ``name`` is free text; used as a path it must never leave the results folder
(``name: ../../x`` or an absolute name), so :func:`safe_name` keeps letters, digits, ``.``,
``_`` and ``-`` only.  :func:`prepare_folder` checks a user's ``--out`` before any work is
done: a folder that exists or can be created and written, naming what is wrong otherwise.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

#: Longest file-name component most file systems accept (bytes).
MAX_COMPONENT_BYTES = 255


class OutputPathError(ValueError):
    """An output path that cannot be used; the message names it and says why."""


def safe_name(name: str, limit: int = 100) -> str:
    """A file-name component from free text: ``[A-Za-z0-9._-]`` only, no leading dot, at most
    ``limit`` characters, never empty."""
    text = re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).lstrip("._")[:limit].rstrip("._")
    return text or "unnamed"


def check_path_text(path: Path) -> None:
    """No NUL byte, no component longer than the file system allows."""
    text = str(path)
    if "\x00" in text:
        raise OutputPathError(f"{text!r}: an output path cannot hold a NUL character")
    for part in Path(text).parts:
        if len(os.fsencode(part)) > MAX_COMPONENT_BYTES:
            raise OutputPathError(f"{text[:60]}...: the component '{part[:30]}...' is {len(os.fsencode(part))} bytes; "
                                  f"file systems allow {MAX_COMPONENT_BYTES}")


def prepare_folder(folder: Path) -> Path:
    """Create ``folder`` (and its parents) if needed and check it can be written; returns it."""
    folder = Path(folder)
    check_path_text(folder)
    for parent in [folder, *folder.parents]:
        if parent.exists() and not parent.is_dir():
            what = "is a file" if parent == folder else f"is under {parent}, which is a file"
            raise OutputPathError(f"{folder}: {what}, not a folder; choose another --out")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except PermissionError:
        raise OutputPathError(f"{folder}: cannot be created (permission denied)") from None
    except OSError as error:
        raise OutputPathError(f"{folder}: cannot be created ({error.strerror or error})") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputPathError(f"{folder}: cannot be written (permission denied)")
    return folder


def results_folder(out: Path | None, scenario_name: str, *subfolders: str) -> Path:
    """``out``, or ``results/<safe scenario name>/<subfolders>``, prepared for writing."""
    folder = Path(out) if out is not None else Path("results", safe_name(scenario_name), *subfolders)
    return prepare_folder(folder)


def output_file(out: Path | None, scenario_name: str, suffix: str) -> Path:
    """A file to write: ``out`` itself, or ``<out>/<safe name><suffix>`` when ``out`` is a folder,
    or ``<safe name><suffix>`` in the current folder when ``out`` is not given."""
    name = safe_name(scenario_name) + suffix
    if out is None:
        return Path(name)
    out = Path(out)
    check_path_text(out)
    if out.is_dir() or str(out).endswith(os.sep):
        return prepare_folder(out) / name
    prepare_folder(out.parent if str(out.parent) else Path("."))
    return out
