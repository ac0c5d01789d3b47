"""A self-contained HTML page: sections of text, tables and figures, every PNG embedded as a data URI.

The page needs no network and no other file: it opens from a USB stick or an e-mail attachment. It
starts with a table of contents of its sections (level 2, with their level-3 parts); every figure and
table carries a caption, and terms are defined in definition lists where they are used.
"""

from __future__ import annotations

import base64
import html
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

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


@dataclass
class Figure:
    """A PNG file and its caption (required: the page explains every figure)."""

    path: Path
    caption: str


@dataclass
class Table:
    """Rows of cells under a header. Floats are shown with ``digits`` decimals, or in scientific
    notation where that would show a non-zero value as 0; NaN is shown as "n/a"."""

    header: Sequence[str]
    rows: Sequence[Sequence[object]]
    caption: str = ""
    digits: int = 3


@dataclass
class Section:
    """A titled part of the page: paragraphs, definitions (term, meaning), notes (highlighted), then
    tables, figures and preformatted blocks, in that order. ``level`` 2 is a chapter, 3 a part of it."""

    title: str
    paragraphs: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    preformatted: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    definitions: list[tuple[str, str]] = field(default_factory=list)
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
            return f"<td>{shown}</td>"
    return f'<td class="num">{shown}</td>'


def table_html(table: Table) -> str:
    """One table as HTML."""
    head = "".join(f'<th scope="col">{html.escape(str(h))}</th>' for h in table.header)
    body = "".join("<tr>" + "".join(_cell(v, table.digits) for v in row) + "</tr>" for row in table.rows)
    caption = f"<caption>{html.escape(table.caption)}</caption>" if table.caption else ""
    return f"<table>{caption}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def figure_html(figure: Figure) -> str:
    """One figure as HTML, its PNG embedded; ``ValueError`` for a figure without a caption."""
    if not figure.caption.strip():
        raise ValueError(f"figure {figure.path} has no caption")
    data = base64.b64encode(Path(figure.path).read_bytes()).decode("ascii")
    caption = html.escape(figure.caption)
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{caption}">'
        f"<figcaption>{caption}</figcaption></figure>"
    )


def _definitions_html(definitions: Sequence[tuple[str, str]]) -> str:
    items = "".join(f"<dt>{html.escape(t)}</dt><dd>{html.escape(d)}</dd>" for t, d in definitions)
    return f"<dl>{items}</dl>"


def section_html(section: Section, anchor: str) -> str:
    """One section as HTML, its heading with the id ``anchor``."""
    level = section.level
    parts = [f'<h{level} id="{anchor}">{html.escape(section.title)}</h{level}>']
    parts += [f"<p>{html.escape(p)}</p>" for p in section.paragraphs]
    if section.definitions:
        parts.append(_definitions_html(section.definitions))
    parts += [f'<p class="note">{html.escape(n)}</p>' for n in section.notes]
    parts += [table_html(t) for t in section.tables]
    parts += [figure_html(f) for f in section.figures]
    parts += [f"<pre>{html.escape(p)}</pre>" for p in section.preformatted]
    return "\n".join(parts)


def anchors(sections: Sequence[Section]) -> list[str]:
    """A unique id per section, from its title."""
    seen: dict[str, int] = {}
    ids = []
    for section in sections:
        slug = re.sub(r"[^a-z0-9]+", "-", section.title.lower()).strip("-") or "section"
        seen[slug] = seen.get(slug, 0) + 1
        ids.append(slug if seen[slug] == 1 else f"{slug}-{seen[slug]}")
    return ids


def _contents(sections: Sequence[Section], ids: Sequence[str]) -> str:
    """The table of contents: level-2 sections, their deeper parts nested."""
    tree: list[tuple[str, list[str]]] = []
    for section, anchor in zip(sections, ids, strict=True):
        link = f'<a href="#{anchor}">{html.escape(section.title)}</a>'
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
    path: Path, title: str, sections: Sequence[Section], meta: Mapping[str, str] | None = None
) -> Path:
    """Write the page to ``path`` (a key-value table of ``meta`` under the title, then the contents)
    and return it."""
    meta_rows = "".join(
        f'<tr><th scope="row">{html.escape(k)}</th><td>{html.escape(v)}</td></tr>'
        for k, v in (meta or {}).items()
    )
    meta_table = f"<table>{meta_rows}</table>" if meta_rows else ""
    ids = anchors(sections)
    body = "\n".join(section_html(s, anchor) for s, anchor in zip(sections, ids, strict=True))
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
