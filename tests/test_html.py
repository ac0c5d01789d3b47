"""The self-contained HTML page: embedded figures load in a real browser, tables escape their cells."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from morphevo.study.html import Figure, Section, Table, table_html, write_page
from tests.browser import check_page


def _png(path: Path, colour: str) -> Path:
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.fill_between([0, 1], [0, 1], color=colour)
    fig.savefig(path)
    plt.close(fig)
    return path


def test_table_escapes_and_formats():
    out = table_html(Table(["name", "r"], [["<b>", 0.123456]], digits=2))
    assert "&lt;b&gt;" in out and "0.12" in out and "<b>" not in out


def test_page_is_self_contained_and_renders(tmp_path):
    figures = [Figure(_png(tmp_path / f"{c}.png", c), f"a {c} figure") for c in ("red", "blue")]
    page = write_page(
        tmp_path / "report" / "report.html",
        "A report",
        [Section("Figures", ["Two figures."], [Table(["a"], [[1.0]])], figures)],
        meta={"seed": "1"},
    )
    for f in figures:
        f.path.unlink()  # the page must not need them any more
    text = page.read_text()
    assert "data:image/png;base64," in text and 'src="file' not in text
    check = check_page(page, height=1200)
    assert (check.images_loaded, check.images_total) == (2, 2)
    assert check.console_errors == []
    # Not blank: the screenshot holds the red and blue of the two figures.
    rgb = check.screenshot[..., :3]
    assert np.any((rgb[..., 0] > 0.9) & (rgb[..., 2] < 0.2))
    assert np.any((rgb[..., 2] > 0.9) & (rgb[..., 0] < 0.2))
