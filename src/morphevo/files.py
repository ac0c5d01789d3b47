"""Files a person names: JSON read (a body, a genome, a phenotype) and outputs checked and written, with
errors that name the file, never a traceback.

Reading refuses with a ``MorphevoError`` a file that cannot be read, is larger than ``MAX_FILE_BYTES``, is not
UTF-8 text, is not JSON, nests deeper than Python's parser can follow, or holds a whole number of more
than ``MAX_DIGITS`` digits (Python refuses to convert those beyond 4300; none of our files needs more
than 20). An output is checked before any work (``check_output``): not a folder, in a folder that
exists and can be written, with one of the suffixes its writer needs.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from morphevo.errors import MorphevoError
from morphevo.limits import MAX_FILE_BYTES

#: Digits of the longest whole number a file may hold (a seed or an id has at most 19).
MAX_DIGITS = 30


def _whole_number(text: str) -> int:
    if len(text.lstrip("-")) > MAX_DIGITS:
        raise MorphevoError(f"a whole number of {len(text.lstrip('-'))} digits (at most {MAX_DIGITS})")
    return int(text)


def parse_json(text: str, source: str, constants_as_names: bool = False) -> Any:
    """The JSON value in ``text``; ``source`` names it in errors. With ``constants_as_names``,
    ``NaN`` and ``Infinity`` stay the strings ``"NaN"``, ``"Infinity"`` for the reader to refuse."""
    constant = (lambda name: name) if constants_as_names else None
    try:
        return json.loads(text, parse_int=_whole_number, parse_constant=constant)
    except json.JSONDecodeError as exc:
        raise MorphevoError(f"{source}: not valid JSON ({exc})") from None
    except RecursionError:
        raise MorphevoError(f"{source}: nested too deeply to read") from None
    except MorphevoError as exc:
        raise MorphevoError(f"{source}: {exc}") from None


def read_text(path: str | Path, kind: str) -> str:
    """The UTF-8 text of the file ``path``; ``kind`` says what it should be ("body", "genome")."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise MorphevoError(
                f"{path}: {size:,} bytes is larger than a {kind} file can be ({MAX_FILE_BYTES:,} bytes)"
            )
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise MorphevoError(f"{path}: cannot read {kind} file ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise MorphevoError(f"{path}: not a {kind} file (not UTF-8 text)") from None


def read_json(path: str | Path, kind: str, constants_as_names: bool = False) -> Any:
    """The JSON value in the file ``path`` (see ``read_text`` and ``parse_json``)."""
    return parse_json(read_text(path, kind), str(path), constants_as_names)


def json_text(data: dict[str, Any]) -> str:
    """Canonical JSON text of an object: one line per top-level key (floats as shortest repr)."""
    lines = [f"  {json.dumps(key)}: {json.dumps(value)}" for key, value in data.items()]
    return "{\n" + ",\n".join(lines) + "\n}\n"


def _not_empty(path: str | Path, kind: str) -> None:
    if not str(path):
        raise MorphevoError(f"the {kind} to write is an empty path")


def check_output(
    path: str | Path, kind: str, suffixes: Sequence[str] = (), make_folders: bool = False
) -> Path:
    """``path`` as a file that can be written: not a folder, its folder existing and writable (with
    ``make_folders``, for a writer that makes it: the nearest existing one), its suffix one of
    ``suffixes`` (any when empty); else ``MorphevoError`` naming ``kind`` ("body file")."""
    _not_empty(path, kind)
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise MorphevoError(f"{path}: a {kind} must end in {' or '.join(suffixes)}")
    if make_folders and not path.parent.exists():
        check_output_folder(path.parent, f"folder of the {kind}")
        return path
    try:
        if path.is_dir():
            raise MorphevoError(f"{path} is a folder, not a {kind}: name a file in it")
        folder = path.parent
        if not folder.is_dir():
            what = "is not a folder" if folder.exists() else "does not exist"
            raise MorphevoError(f"cannot write {path}: the folder {folder} {what}")
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise MorphevoError(f"cannot write {path} ({exc.strerror or exc})") from None
    return path


def check_output_folder(path: str | Path, kind: str) -> Path:
    """``path`` as a folder to write in: an existing folder we can write in, or a path whose nearest
    existing parent is one (the folder is made later); else ``MorphevoError`` naming ``kind``."""
    _not_empty(path, kind)
    path = existing = Path(path)
    try:
        while not existing.exists() and existing.parent != existing:
            existing = existing.parent
        if not existing.is_dir() and existing == path:
            raise MorphevoError(f"cannot use {path} as the {kind}: {path} exists and is not a folder")
        if not existing.is_dir():
            raise MorphevoError(f"cannot use {path} as the {kind}: {existing} is not a folder")
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as exc:
        raise MorphevoError(
            f"cannot write in {existing} (for the {kind} {path}): {exc.strerror or exc}"
        ) from None
    return path


def write_text(path: str | Path, text: str, kind: str) -> None:
    """Write ``text`` to ``path`` whole or not at all (a temporary file renamed over it)."""
    path = check_output(path, kind)
    temporary = path.with_name(f".{path.name}.tmp")
    try:
        temporary.write_text(text, encoding="utf-8")
        os.replace(temporary, path)
    except OSError as exc:
        temporary.unlink(missing_ok=True)
        raise MorphevoError(f"cannot write {path} ({exc.strerror or exc})") from None
