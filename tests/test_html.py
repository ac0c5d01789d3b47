"""The self-contained HTML page: valid, embedded figures load in a real browser, tables escape their cells,
numbers are shown so that none reads as 0, the contents link to every section."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from morphevo.report.html import Figure, Section, Table, anchors, figure_html, number, table_html, write_page
from tests.browser import check_page
from tests.html_check import check_html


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
    figures = [Figure(_png(tmp_path / f"{c}.png", c), f"a {c} figure") for c in ("red", "blue")]
    sections = [
        Section("Figures", ["Two figures."], [Table(["a"], [[1.0]])], figures, definitions=[("a", "b")]),
        Section("A part", notes=["Careful."], level=3),
    ]
    page = write_page(tmp_path / "report" / "report.html", "A report", sections, meta={"seed": "1"})
    for f in figures:
        f.path.unlink()  # the page must not need them any more
    text = page.read_text()
    parts = check_html(text)
    assert parts.links == ["figures", "a-part"] and parts.captions == ["a red figure", "a blue figure"]
    assert '<p class="note">Careful.</p>' in text and "<dt>a</dt><dd>b</dd>" in text
    check = check_page(page, height=1200)
    assert (check.images_loaded, check.images_total) == (2, 2)
    assert check.console_errors == []
    # Not blank: the screenshot holds the red and blue of the two figures.
    rgb = check.screenshot[..., :3]
    assert np.any((rgb[..., 0] > 0.9) & (rgb[..., 2] < 0.2))
    assert np.any((rgb[..., 2] > 0.9) & (rgb[..., 0] < 0.2))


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
