"""Reading a settings file: TOML, with errors that name the file."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from morphevo.errors import MorphevoError
from morphevo.files import read_text


def read_toml(path: str | Path, kind: str) -> dict[str, Any]:
    """The table in the TOML file ``path`` (read by ``files.read_text``: a regular file of at most
    ``limits.MAX_FILE_BYTES``); an unreadable or malformed file raises ``MorphevoError``.

    ``kind`` says what the file is in messages ("settings", "job").
    """
    text = read_text(path, kind)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MorphevoError(f"{path}: not valid TOML: {exc}") from None
