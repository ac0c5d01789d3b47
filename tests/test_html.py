"""The self-contained HTML page: valid, embedded figures load in a real browser, tables escape their cells,
numbers are shown so that none reads as 0, the contents link to every section."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from morphevo.report.html import (
    Definition,
    Figure,
    Section,
    Table,
    anchors,
    figure_html,
    number,
    table_html,
    term,
    write_page,
)
from tests.browser import check_page
from tests.html_check import check_html, repeated_sentences, sentences


def _png(path: Path, colour: str) -> Path:
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.fill_between([0, 1], [0, 1], color=colour)
    fig.savefig(path)
    plt.close(fig)
    return path


def test_table_escapes_and_formats():
    out = table_html(Table(["name", "r"], [["<b>", 0.123456], ["n", 3], ["text", "1.5 (x)"]], digits=2))
    assert "&lt;b&gt;" in out and "<b>" not in out
    assert '<td class="num">0.12</td>' in out and '<td class="num">3</td>' in out
    assert '<td class="num">1.5 (x)</td>' in out and "<td>text</td>" in out


def test_numbers_never_read_as_zero():
    assert number(0.0123) == "0.012" and number(0.0) == "0.000" and number(float("nan")) == "n/a"
    assert number(-2.26e-6) == "-2.26e-06" and float(number(4e-4)) == pytest.approx(4e-4)
    assert number(1e-7, digits=4) == "1.000e-07"


def test_anchors_are_unique_slugs():
    sections = [Section("Fig. 6: sensory input"), Section("Fig. 6: sensory input"), Section("θ")]
    assert anchors(sections) == ["fig-6-sensory-input", "fig-6-sensory-input-2", "section"]


def test_a_figure_needs_a_caption(tmp_path):
    with pytest.raises(ValueError, match="no caption"):
        figure_html(Figure(_png(tmp_path / "a.png", "red"), " "))


def test_page_is_self_contained_valid_and_renders(tmp_path):
    figures = [
        Figure(_png(tmp_path / f"{c}.png", c), f"A {c} figure.", kind="Fig. 1", reading="Red means hot.")
        for c in ("red", "blue")
    ]
    words = [
        Definition("hot", "hot", f"what {term('warm', 'warm')} becomes"),
        Definition("warm", "warm", "w"),
    ]
    sections = [
        Section("Figures", [f"Two {term('hot', 'hot')} figures."], [Table(["a"], [[1.0]])], figures),
        Section("A part", notes=["Careful."], level=3),
    ]
    unused = Definition("cold", "cold", "not linked, so not in the glossary")
    page = write_page(
        tmp_path / "report" / "report.html", "A report", sections, {"seed": "1"}, [unused, *words]
    )
    for f in figures:
        f.path.unlink()  # the page must not need them any more
    text = page.read_text()
    parts = check_html(text)
    assert parts.links[:3] == ["figures", "a-part", "glossary"]  # the contents, the glossary last
    # The first figure of its kind says how to read it; the second links back to it.
    assert parts.captions == ["A red figure. Red means hot.", "A blue figure. Read as Fig. 1 above."]
    assert '<figure id="figure-fig-1">' in text and '<a href="#figure-fig-1">Fig. 1 above</a>' in text
    assert 'Two <a href="#term-hot">hot</a> figures.' in text and '<p class="note">Careful.</p>' in text
    # The glossary holds the terms linked, and those their meanings link to, each once.
    assert '<dt id="term-hot">hot</dt><dd>what <a href="#term-warm">warm</a> becomes</dd>' in text
    assert '<dt id="term-warm">warm</dt>' in text and "cold" not in text
    check = check_page(page, height=1200)
    assert (check.images_loaded, check.images_total) == (2, 2)
    assert check.console_errors == []
    # Not blank: the screenshot holds the red and blue of the two figures.
    rgb = check.screenshot[..., :3]
    assert np.any((rgb[..., 0] > 0.9) & (rgb[..., 2] < 0.2))
    assert np.any((rgb[..., 2] > 0.9) & (rgb[..., 0] < 0.2))


def test_a_link_to_an_undefined_term_is_refused(tmp_path):
    with pytest.raises(ValueError, match="links to the term 'nowhere', which it does not define"):
        write_page(tmp_path / "p.html", "p", [Section("s", [term("nowhere", "x")])], definitions=[])
    assert not (tmp_path / "p.html").exists()


def test_the_checks_catch_what_they_look_for(tmp_path):
    """A console error, a broken image and invalid HTML are each found (the checks can fail)."""
    page = tmp_path / "bad.html"
    page.write_text(
        "<!DOCTYPE html><html lang=en><head><meta charset=utf-8><title>bad</title></head><body>"
        '<img src="data:image/png;base64,AAAA" alt="broken"><script>notDefined();</script></body></html>'
    )
    check = check_page(page, height=400)
    assert check.images_total == 1 and check.images_loaded == 0
    assert any("notDefined" in line for line in check.console_errors)
    head = "<!DOCTYPE html><html><head><title>x</title></head><body>"
    with pytest.raises(Exception, match="End tag \\(div\\) seen too early"):
        check_html(f"{head}<p></div></body></html>")
    with pytest.raises(AssertionError, match="img loads http"):
        check_html(f'{head}<img src="http://example.org/a.png" alt="a"></body></html>')
    with pytest.raises(AssertionError, match="links to ids that do not exist"):
        check_html(f'{head}<a href="#nowhere">x</a></body></html>')


def test_a_sentence_said_twice_is_found():
    head = "<!DOCTYPE html><html><head><title>x</title></head><body>"
    said = "A sentence long enough to count, eighty characters or more, said here and said again."
    twice = f"{head}<p>{said} Short.</p><figure><figcaption>Fig. 2 shows it. {said}</figcaption></figure>"
    assert repeated_sentences(f"{twice}<nav><p>{said}</p></nav></body></html>") == {said: 2}
    assert sentences(f"{head}<p>See Fig. 5 and Eq. 4 here. Then (a) more.</p>") == [
        "See Fig. 5 and Eq. 4 here.",
        "Then (a) more.",
    ]
