"""Checks of a self-contained HTML page: valid HTML5, nothing loaded from elsewhere, every image a PNG
that decodes, every figure captioned, every link to an id that exists."""

from __future__ import annotations

import base64
import io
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
