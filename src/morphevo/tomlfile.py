"""Reading a settings file: TOML, with errors that name the file."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from morphevo.errors import MorphevoError


def read_toml(path: str | Path, kind: str) -> dict[str, Any]:
    """The table in the TOML file ``path``; an unreadable or malformed file raises ``MorphevoError``.

    ``kind`` says what the file is in messages ("settings", "job").
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MorphevoError(f"cannot read {kind} file {path}: {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MorphevoError(f"{path}: not valid TOML: {exc}") from None
