"""Files a person names: every file read (``read_bytes``), JSON read (a body, a genome, a phenotype), and
outputs checked and written, with errors that name the file, never a traceback.

Reading refuses with a ``MorphevoError`` what is not a regular file (a folder, a device such as
``/dev/zero``, a FIFO, a socket), a file that cannot be read or is larger than its limit
(``MAX_FILE_BYTES``; at most one byte more is ever read, so a file that grows without end is refused
too), one that is not UTF-8 text, not JSON, nests deeper than Python's parser can follow, or holds a
whole number of more than ``MAX_DIGITS`` digits (Python refuses to convert those beyond 4300; none of
our files needs more than 20). An output is checked before any work (``check_output``,
``check_output_folder``): not a folder, not a special file, in a folder that exists and can be written,
one that can be made (it is made and removed, or an existing one opened for appending), with one of
the suffixes its writer needs.
"""

from __future__ import annotations

import json
import os
import secrets
import stat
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


def _kind_of(mode: int) -> str:
    """What a file that is not a regular one is, in words."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (a named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "a socket" if stat.S_ISSOCK(mode) else "a special file"


def _read_regular(path: Path, kind: str, count: int) -> bytes:
    """At most ``count`` bytes from the start of the regular file ``path`` (``read_bytes``)."""
    cannot = f"{path}: cannot read {kind} file"
    try:
        mode = path.stat().st_mode
        if not stat.S_ISREG(mode):
            raise MorphevoError(f"{cannot} (it is {_kind_of(mode)}, not a regular file)")
        flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
        with os.fdopen(os.open(path, flags), "rb") as handle:
            mode = os.fstat(handle.fileno()).st_mode  # the file opened, should the path have changed
            if not stat.S_ISREG(mode):
                raise MorphevoError(f"{cannot} (it is {_kind_of(mode)}, not a regular file)")
            return handle.read(count)
    except OSError as exc:
        raise MorphevoError(f"{cannot} ({exc.strerror or exc})") from None


def read_bytes(path: str | Path, kind: str, limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them (one more byte is read to know
    there are more); ``kind`` says what it should be ("body", "settings"). Opened without blocking, so a
    FIFO without a writer is refused as the other special files are, never waited for."""
    path = Path(path)
    data = _read_regular(path, kind, limit + 1)
    if len(data) > limit:
        raise MorphevoError(f"{path}: larger than a {kind} file can be ({limit:,} bytes, docs/limits.md)")
    return data


def read_head(path: str | Path, kind: str, size: int) -> bytes:
    """The first ``size`` bytes (fewer in a shorter file) of the regular file ``path`` (``read_bytes``)."""
    return _read_regular(Path(path), kind, size)


def read_text(path: str | Path, kind: str, limit: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` (``read_bytes``)."""
    try:
        return read_bytes(path, kind, limit).decode("utf-8")
    except UnicodeDecodeError:
        raise MorphevoError(f"{path}: cannot read {kind} file (not UTF-8 text)") from None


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


def _check_not_special(path: Path, kind: str) -> None:
    """Refuse an existing ``path`` that is neither a regular file nor a folder (a device, a FIFO)."""
    try:
        mode = path.stat().st_mode
    except (FileNotFoundError, NotADirectoryError):  # nothing there yet (the folder is checked next)
        return
    if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
        raise MorphevoError(f"cannot write {path}: it is {_kind_of(mode)}, not a {kind}")


def _check_writable(folder: Path) -> None:
    """A file made and removed in ``folder`` (``OSError`` if it cannot be): the only proof that works
    for every user, root included, and every file system (read-only ones, ``/proc``)."""
    with tempfile.TemporaryFile(dir=folder):
        pass


def _try_making(path: Path, folder: bool) -> None:
    """Prove that ``path`` (a file, or with ``folder`` a folder) can be made, names too long included:
    make the folders missing above it (and a missing folder ``path``) and, for a missing file, a probe
    beside it whose name is as long, then remove all that was made (``OSError`` if it cannot be). The
    file itself is never made here: another process may be making it at this moment (two writers
    starting on one new store). An existing file is opened for appending, writing nothing, in a folder
    that takes a file; an existing folder must take a file. A folder another process makes meanwhile
    counts as existing."""
    made: list[Path] = []
    try:
        for level in [*reversed(path.parents), path]:
            if level.exists():
                continue
            if level == path and not folder:
                _probe(level)
                return
            try:
                level.mkdir()
            except FileExistsError:  # another process made it meanwhile: it exists, and is not ours
                continue
            made.append(level)
        if path not in made:
            _check_writable(path if folder else path.parent)
            if not folder:
                with path.open("ab"):
                    pass
    finally:
        for level in reversed(made):
            level.rmdir()


def _probe(path: Path) -> None:
    """Make and remove a file beside ``path`` whose name has as many bytes (``OSError`` if it cannot be):
    what making ``path`` would meet (the folder's permissions, the name's length), without ``path``."""
    length = len(os.fsencode(path.name))
    for _ in range(8):  # a short random name may be taken
        probe = path.with_name(secrets.token_hex(128)[:length])
        try:
            os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL))
        except FileExistsError:
            continue
        probe.unlink()
        return
    raise FileExistsError(f"no free name of {length} bytes beside {path} to probe with")


def check_output(
    path: str | Path, kind: str, suffixes: Sequence[str] = (), make_folders: bool = False
) -> Path:
    """``path`` as a file that can be written: not a folder nor a special file (a device, a FIFO), its
    folder existing (with ``make_folders``, for a writer that makes it, any folders missing can be
    made), the file one that can be made there (``_try_making``), its suffix one of ``suffixes`` (any
    when empty); else ``MorphevoError`` naming ``kind`` ("body file")."""
    _not_empty(path, kind)
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise MorphevoError(f"{path}: a {kind} must end in {' or '.join(suffixes)}")
    try:
        if make_folders and not path.parent.exists():
            check_output_folder(path.parent, f"folder of the {kind}")
        else:
            if path.is_dir():
                raise MorphevoError(f"{path} is a folder, not a {kind}: name a file in it")
            _check_not_special(path, kind)
            folder = path.parent
            if not folder.is_dir():
                what = "is not a folder" if folder.exists() else "does not exist"
                raise MorphevoError(f"cannot write {path}: the folder {folder} {what}")
        _try_making(path, folder=False)
    except OSError as exc:
        raise MorphevoError(f"cannot write {path} ({exc.strerror or exc})") from None
    return path


#: Levels of folders below an output folder that its writers fill (a job's DIR/trajectories/NAME/).
_OUTPUT_DEPTH = 2


def _special_inside(folder: Path) -> Path | None:
    """The first entry in ``folder`` or its folders down to ``_OUTPUT_DEPTH`` levels (links followed for
    its kind, not into folders) that is neither a regular file nor a folder: a writer naming it would
    block on a FIFO or write into a device."""
    pending = [(folder, 0)]
    while pending:
        current, depth = pending.pop()
        with os.scandir(current) as entries:
            for entry in entries:
                try:
                    mode = entry.stat().st_mode
                except OSError:  # a dangling link: a writer makes the file it names
                    continue
                if stat.S_ISDIR(mode):
                    if depth < _OUTPUT_DEPTH and not entry.is_symlink():
                        pending.append((Path(entry.path), depth + 1))
                elif not stat.S_ISREG(mode):
                    return Path(entry.path)
    return None


def check_output_folder(path: str | Path, kind: str) -> Path:
    """``path`` as a folder to write in: an existing folder we can write in that holds no special file
    (a device, a FIFO) where its writers write (``_special_inside``), or a path whose nearest existing
    parent is a folder we can write in (the folder is made later); else ``MorphevoError`` naming
    ``kind``."""
    _not_empty(path, kind)
    path = existing = Path(path)
    try:
        while not existing.exists() and existing.parent != existing:
            existing = existing.parent
        if not existing.is_dir() and existing == path:
            raise MorphevoError(f"cannot use {path} as the {kind}: {path} exists and is not a folder")
        if not existing.is_dir():
            raise MorphevoError(f"cannot use {path} as the {kind}: {existing} is not a folder")
        _check_writable(existing)
        _try_making(path, folder=True)
        special = _special_inside(path) if existing == path else None
    except OSError as exc:
        raise MorphevoError(
            f"cannot write in {existing} (for the {kind} {path}): {exc.strerror or exc}"
        ) from None
    if special is not None:
        raise MorphevoError(f"cannot use {path} as the {kind}: {special} in it is not a regular file")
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
