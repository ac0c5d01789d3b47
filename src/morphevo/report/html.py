"""A self-contained HTML page: sections of text, tables and figures, every PNG embedded as a data URI.

The page needs no network and no other file: it opens from a USB stick or an e-mail attachment. It
starts with a table of contents of its sections (level 2, with their level-3 parts); every figure and
table carries a caption. Any text may link a word to its definition with ``term`` (``[shown](#term-key)``
in the text); the page ends with a glossary of exactly the definitions it links to, each said once. A
figure or table of a ``kind`` that recurs (one per experiment, say) explains how to read it (``reading``)
at its first occurrence only; the later ones link back to it.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1150px; margin: 2em auto; padding: 0 1em; color: #222;
  line-height: 1.4; }
h1 { border-bottom: 2px solid #444; padding-bottom: .2em; }
h2 { margin-top: 2.2em; border-bottom: 1px solid #bbb; }
h3 { margin-top: 1.6em; }
nav { font-size: .92em; }
nav ul { margin: .1em 0 .4em; }
table { border-collapse: collapse; margin: 1em 0; font-size: .9em; }
caption { caption-side: top; text-align: left; font-size: .95em; color: #444; padding-bottom: .3em; }
th, td { border: 1px solid #bbb; padding: .25em .6em; text-align: left; vertical-align: top; }
th { background: #eee; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
figure { margin: 1em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #444; max-width: 60em; }
dl { display: grid; grid-template-columns: max-content auto; gap: .2em 1em; font-size: .92em; }
dt { font-weight: 600; }
dd { margin: 0; }
p.note { border-left: 4px solid #E69F00; background: #fff8e6; padding: .4em .8em; }
pre { background: #f6f6f6; padding: .8em; overflow-x: auto; font-size: .85em; }
"""


_NUMBER = re.compile(r"[-+]?\d[\d,]*(\.\d+)?(e[-+]?\d+)?( \([^)]*\))?")
#: A link inside text: ``[shown](#anchor)``.
_LINK = re.compile(r"\[([^\[\]]+)\]\(#([a-z0-9-]+)\)")
#: The anchors of glossary entries start with this.
TERM = "term-"


def term(key: str, shown: str) -> str:
    """Text that shows ``shown`` linked to the glossary's definition ``key``."""
    return f"[{shown}](#{TERM}{key})"


def slug(text: str) -> str:
    """An id made of ``text``: lower case letters and digits joined by '-'."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def _text(value: str) -> str:
    """``value`` escaped as HTML, its links made."""
    return _LINK.sub(r'<a href="#\2">\1</a>', html.escape(value))


def plain(value: str) -> str:
    """``value`` without its link markup (its shown words kept)."""
    return _LINK.sub(r"\1", value)


def linked(value: str) -> list[str]:
    """The anchors ``value`` links to."""
    return [m.group(2) for m in _LINK.finditer(value)]


@dataclass
class Figure:
    """A PNG file and its caption (required: the page explains every figure). Figures of one ``kind``
    (its name as a reader says it, "Figs. 10, 12") share a ``reading``: how to read them, added to the
    caption of the first one only (the later ones link back to it)."""

    path: Path
    caption: str
    kind: str = ""
    reading: str = ""


@dataclass
class Table:
    """Rows of cells under a header. Floats are shown with ``digits`` decimals, or in scientific
    notation where that would show a non-zero value as 0; NaN is shown as "n/a"."""

    header: Sequence[str]
    rows: Sequence[Sequence[object]]
    caption: str = ""
    digits: int = 3
    kind: str = ""
    reading: str = ""


@dataclass(frozen=True)
class Definition:
    """A glossary entry: the term (its element's id is ``term-`` + ``key``) and what it means."""

    key: str
    name: str
    meaning: str


@dataclass
class Section:
    """A titled part of the page: paragraphs, definitions, notes (highlighted), then tables, figures and
    preformatted blocks, in that order. ``level`` 2 is a chapter, 3 a part of it."""

    title: str
    paragraphs: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    preformatted: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    definitions: list[Definition] = field(default_factory=list)
    level: int = 2


def number(value: float, digits: int = 3) -> str:
    """``value`` with ``digits`` decimals; scientific where that would round a non-zero value to 0."""
    if math.isnan(value):
        return "n/a"
    if value != 0 and abs(value) < 0.5 * 10.0**-digits:
        return f"{value:.{max(digits - 1, 1)}e}"
    return f"{value:.{digits}f}"


def _cell(value: object, digits: int) -> str:
    """A table cell: numbers (and text that is one) right-aligned, floats with ``digits`` decimals."""
    if isinstance(value, float):
        shown = number(value, digits)
    elif isinstance(value, int) and not isinstance(value, bool):
        shown = str(value)
    else:
        shown = html.escape(str(value))
        if not _NUMBER.fullmatch(shown):
            return f"<td>{_text(str(value))}</td>"
    return f'<td class="num">{shown}</td>'


_Captioned = TypeVar("_Captioned", Table, Figure)


def _id(anchor: str) -> str:
    return f' id="{anchor}"' if anchor else ""


def table_html(table: Table, anchor: str = "") -> str:
    """One table as HTML (with the id ``anchor``, if given)."""
    head = "".join(f'<th scope="col">{_text(str(h))}</th>' for h in table.header)
    body = "".join("<tr>" + "".join(_cell(v, table.digits) for v in row) + "</tr>" for row in table.rows)
    caption = f"<caption>{_text(table.caption)}</caption>" if table.caption else ""
    return f"<table{_id(anchor)}>{caption}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def figure_html(figure: Figure, anchor: str = "") -> str:
    """One figure as HTML, its PNG embedded (with the id ``anchor``, if given); ``ValueError`` for a
    figure without a caption."""
    if not figure.caption.strip():
        raise ValueError(f"figure {figure.path} has no caption")
    data = base64.b64encode(Path(figure.path).read_bytes()).decode("ascii")
    alt = html.escape(plain(figure.caption), quote=True)
    return (
        f'<figure{_id(anchor)}><img src="data:image/png;base64,{data}" alt="{alt}">'
        f"<figcaption>{_text(figure.caption)}</figcaption></figure>"
    )


def _definitions_html(definitions: Sequence[Definition]) -> str:
    items = "".join(
        f'<dt id="{TERM}{d.key}">{_text(d.name)}</dt><dd>{_text(d.meaning)}</dd>' for d in definitions
    )
    return f"<dl>{items}</dl>"


def section_html(section: Section, anchor: str, captions: Mapping[int, tuple[str, str]] | None = None) -> str:
    """One section as HTML, its heading with the id ``anchor``; ``captions`` gives figures and tables (by
    ``id``) the caption and id the page gives them (``_read_once``)."""
    level = section.level
    captions = captions or {}

    def placed(item: _Captioned) -> tuple[_Captioned, str]:
        caption, item_anchor = captions.get(id(item), (item.caption, ""))
        return dataclasses.replace(item, caption=caption), item_anchor

    parts = [f'<h{level} id="{anchor}">{_text(section.title)}</h{level}>']
    parts += [f"<p>{_text(p)}</p>" for p in section.paragraphs]
    if section.definitions:
        parts.append(_definitions_html(section.definitions))
    parts += [f'<p class="note">{_text(n)}</p>' for n in section.notes]
    parts += [table_html(*placed(t)) for t in section.tables]
    parts += [figure_html(*placed(f)) for f in section.figures]
    parts += [f"<pre>{html.escape(p)}</pre>" for p in section.preformatted]
    return "\n".join(parts)


def anchors(sections: Sequence[Section]) -> list[str]:
    """A unique id per section, from its title."""
    seen: dict[str, int] = {}
    ids = []
    for section in sections:
        name = slug(plain(section.title))
        seen[name] = seen.get(name, 0) + 1
        ids.append(name if seen[name] == 1 else f"{name}-{seen[name]}")
    return ids


def _read_once(sections: Sequence[Section]) -> dict[int, tuple[str, str]]:
    """By ``id``, each figure and table of a kind with its caption and id on the page: the first of its
    kind with the kind's reading and an id, the later ones with a link back to it."""
    first: dict[tuple[str, str], str] = {}
    placed: dict[int, tuple[str, str]] = {}
    for section in sections:
        items: list[tuple[str, Table | Figure]] = [
            *(("table", t) for t in section.tables),
            *(("figure", f) for f in section.figures),
        ]
        for what, item in items:
            if not item.kind:
                continue
            anchor = first.get((what, item.kind))
            if anchor is None:
                anchor = first[(what, item.kind)] = f"{what}-{slug(item.kind)}"
                placed[id(item)] = (f"{item.caption} {item.reading}".strip(), anchor)
            else:
                placed[id(item)] = (f"{item.caption} Read as [{item.kind} above](#{anchor}).", "")
    return placed


def glossary(sections: Sequence[Section], definitions: Sequence[Definition]) -> Section:
    """The glossary of the terms ``sections`` link to (and those their meanings link to), in the order
    of ``definitions``; ``ValueError`` for a link to a term without a definition, or two of one key."""
    known = {d.key: d for d in definitions}
    if len(known) != len(definitions):
        raise ValueError("two definitions share a key")
    texts = [
        text
        for s in sections
        for text in (
            s.title,
            *s.paragraphs,
            *s.notes,
            *(t.caption for t in s.tables),
            *(str(h) for t in s.tables for h in t.header),
            *(str(c) for t in s.tables for row in t.rows for c in row),
            *(f.caption for f in s.figures),
            *(item.reading for item in (*s.tables, *s.figures)),
        )
    ]
    wanted = [a[len(TERM) :] for text in texts for a in linked(text) if a.startswith(TERM)]
    used: set[str] = set()
    while wanted:
        key = wanted.pop()
        if key in used:
            continue
        if key not in known:
            raise ValueError(f"the page links to the term {key!r}, which it does not define")
        used.add(key)
        wanted += [a[len(TERM) :] for a in linked(known[key].meaning) if a.startswith(TERM)]
    return Section("Glossary", definitions=[d for d in definitions if d.key in used])


def _contents(sections: Sequence[Section], ids: Sequence[str]) -> str:
    """The table of contents: level-2 sections, their deeper parts nested."""
    tree: list[tuple[str, list[str]]] = []
    for section, anchor in zip(sections, ids, strict=True):
        link = f'<a href="#{anchor}">{html.escape(plain(section.title))}</a>'
        if section.level > 2 and tree:
            tree[-1][1].append(link)
        else:
            tree.append((link, []))
    items = "".join(
        f"<li>{link}"
        + (f"<ul>{''.join(f'<li>{c}</li>' for c in children)}</ul>" if children else "")
        + "</li>"
        for link, children in tree
    )
    return f'<nav aria-label="contents"><h2>Contents</h2><ol>{items}</ol></nav>'


def write_page(
    path: Path,
    title: str,
    sections: Sequence[Section],
    meta: Mapping[str, str] | None = None,
    definitions: Sequence[Definition] = (),
) -> Path:
    """Write the page to ``path`` (a key-value table of ``meta`` under the title, then the contents,
    the sections and the glossary of the ``definitions`` they link to) and return it."""
    meta_rows = "".join(
        f'<tr><th scope="row">{html.escape(k)}</th><td>{html.escape(v)}</td></tr>'
        for k, v in (meta or {}).items()
    )
    meta_table = f"<table>{meta_rows}</table>" if meta_rows else ""
    terms = glossary(sections, definitions)
    sections = [*sections, terms] if terms.definitions else list(sections)
    captions = _read_once(sections)
    ids = anchors(sections)
    body = "\n".join(section_html(s, anchor, captions) for s, anchor in zip(sections, ids, strict=True))
    page = (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>"
        f"<body><header><h1>{html.escape(title)}</h1>{meta_table}</header>\n"
        f"{_contents(sections, ids)}\n<main>\n{body}\n</main></body></html>\n"
    )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page, encoding="utf-8")
    return path
