"""Checks of a self-contained HTML page: valid HTML5, nothing loaded from elsewhere, every image a PNG
that decodes, every figure captioned, every link to an id that exists."""

from __future__ import annotations

import base64
import io
import re
from collections import Counter
from dataclasses import dataclass, field
from html.parser import HTMLParser

import html5lib
import numpy as np
from matplotlib import image as mpimg


@dataclass
class PageParts:
    """What the page holds: ids, internal links, images (decoded), figures with their captions."""

    ids: list[str] = field(default_factory=list)
    links: list[str] = field(default_factory=list)
    images: list[np.ndarray] = field(default_factory=list)
    alts: list[str] = field(default_factory=list)
    captions: list[str] = field(default_factory=list)
    figures: int = 0
    text: list[str] = field(default_factory=list)


class _Collector(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.parts = PageParts()
        self._in_caption = False
        self._skip = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if "id" in a:
            self.parts.ids.append(a["id"] or "")
        if tag in ("style", "script"):
            self._skip += 1
        for name in ("src", "href"):
            value = a.get(name)
            if value is None:
                continue
            if tag == "a" and name == "href":
                assert value.startswith("#"), f"a link out of the page: {value[:80]}"
                self.parts.links.append(value[1:])
            else:
                assert value.startswith("data:image/png;base64,"), f"{tag} loads {value[:80]}"
        if tag == "img":
            png = base64.b64decode(a["src"].split(",", 1)[1], validate=True)
            self.parts.images.append(mpimg.imread(io.BytesIO(png), format="png"))
            self.parts.alts.append(a.get("alt") or "")
        if tag == "figure":
            self.parts.figures += 1
        if tag == "figcaption":
            self._in_caption = True
            self.parts.captions.append("")

    def handle_endtag(self, tag: str) -> None:
        if tag in ("style", "script"):
            self._skip -= 1
        if tag == "figcaption":
            self._in_caption = False

    def handle_data(self, data: str) -> None:
        if self._in_caption:
            self.parts.captions[-1] += data
        if not self._skip:
            self.parts.text.append(data)


def check_html(text: str) -> PageParts:
    """Assert the page is valid HTML5 (html5lib's strict parser: any parse error fails), self-contained
    (every src a PNG data URI, every link internal and to an id that exists, ids unique), every image
    decodes, every figure has a caption, every image an alt text; return its parts."""
    html5lib.HTMLParser(strict=True).parse(text)
    collector = _Collector()
    collector.feed(text)
    parts = collector.parts
    assert len(parts.ids) == len(set(parts.ids)), "duplicate ids"
    missing = sorted(set(parts.links) - set(parts.ids))
    assert not missing, f"links to ids that do not exist: {missing}"
    assert parts.figures == len(parts.captions) == len(parts.images)
    assert all(caption.strip() for caption in parts.captions) and all(parts.alts)
    for pixels in parts.images:
        assert pixels.ndim == 3 and min(pixels.shape[:2]) > 50
    return parts


#: Elements whose text is one block of prose (a link's text belongs to the block around it); headings,
#: table cells and the glossary's terms are names and data, not prose.
_BLOCKS = {"p", "figcaption", "caption", "dd", "li"}
_SENTENCE_END = re.compile(r"(?<=[.!?])\s+(?=[A-Z“\"(\d])")
#: Words whose full stop ends no sentence ("Fig. 5", "Eq. 4").
_ABBREVIATIONS = ("Fig.", "Figs.", "Eq.", "Eqs.", "e.g.", "i.e.", "cf.", "vs.")


class _Blocks(HTMLParser):
    """The text of every prose block outside the table of contents (``nav``), whitespace collapsed."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.blocks: list[str] = []
        self._open: list[list[str]] = []
        self._skip = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag in ("nav", "style", "script"):
            self._skip += 1
        elif tag in _BLOCKS:
            self._open.append([])

    def handle_endtag(self, tag: str) -> None:
        if tag in ("nav", "style", "script"):
            self._skip -= 1
        elif tag in _BLOCKS and self._open:
            text = " ".join("".join(self._open.pop()).split())
            if text and not self._skip:
                self.blocks.append(text)

    def handle_data(self, data: str) -> None:
        if self._open:
            self._open[-1].append(data)


def sentences(text: str) -> list[str]:
    """The page's prose, sentence by sentence: each block's text split after '.', '!' or '?' that a
    space and a capital, a digit or an opening quote or bracket follow (not after "Fig." and the like)."""
    parser = _Blocks()
    parser.feed(text)
    found = []
    for block in parser.blocks:
        pieces: list[str] = []
        for piece in _SENTENCE_END.split(block):
            if pieces and pieces[-1].endswith(_ABBREVIATIONS):
                pieces[-1] += " " + piece
            else:
                pieces.append(piece)
        found += pieces
    return found


def repeated_sentences(text: str, min_length: int = 80) -> dict[str, int]:
    """Sentences of ``min_length`` characters or more that occur more than once, with their counts."""
    counts = Counter(s for s in sentences(text) if len(s) >= min_length)
    return {s: n for s, n in counts.items() if n > 1}


def check_said_once(text: str) -> dict[str, str]:
    """Assert every word is defined once and every explanation said once: each ``term-`` id is a term of
    the glossary (the page's last section), linked to at least once; no sentence of a definition occurs
    anywhere else in the page's prose; no prose sentence of 80 characters or more occurs twice. Return
    the glossary: term id -> its meaning (as text)."""
    assert '<h2 id="glossary">Glossary</h2>' in text, "no glossary"
    glossary = text.split('<h2 id="glossary">Glossary</h2>')[1]
    assert "<h2" not in glossary, "the glossary is not the last section"
    terms = dict(re.findall(r'<dt id="(term-[a-z0-9-]+)">.*?</dt><dd>(.*?)</dd>', glossary))
    assert terms and sorted(re.findall(r'id="(term-[^"]+)"', text)) == sorted(terms)
    links = Counter(re.findall(r'<a href="#(term-[^"]+)">', text))
    assert not [t for t in terms if not links[t]], "glossary terms nothing links to"
    said = Counter(sentences(text))
    for meaning in terms.values():
        for sentence in sentences(f"<p>{meaning}</p>"):
            assert said[sentence] == 1, f"said {said[sentence]} times: {sentence}"
    repeated = repeated_sentences(text)
    assert not repeated, f"said more than once: {repeated}"
    return {key: " ".join(sentences(f"<p>{meaning}</p>")) for key, meaning in terms.items()}
