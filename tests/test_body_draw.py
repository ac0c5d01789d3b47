"""Top-view drawings stay readable: hinge numbers never overlap (long chains are numbered every k-th),
ticks leave room, several bodies share one scale, every drawing says what its marks mean."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from matplotlib.backends.backend_agg import FigureCanvasAgg

from morphevo.body.body import BodyError
from morphevo.body.draw import MIN_SCALE, draw_bodies, save_body_drawing
from morphevo.body.io import body_from_dict, standard_body
from tests.conftest import body_trees


def _chain(hinges: int, face: str = "front") -> dict:
    """A core with a straight chain of hinges on one face (long chains are what evolution grows)."""
    node: dict = {"type": "hinge", "children": {}}
    for k in range(hinges - 1):
        node = {"type": "hinge", "rotation": 90 * (k % 2), "children": {"front": node}}
    return {"type": "core", "children": {face: node}}


def _drawn(figure):
    """Draw the figure; per axes: its hinge-number boxes (display units) and its title."""
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    renderer = canvas.get_renderer()
    return [([t.get_window_extent(renderer) for t in ax.texts], ax) for ax in figure.axes]


def _overlapping(boxes) -> list[tuple[int, int]]:
    return [
        (i, j) for i in range(len(boxes)) for j in range(i + 1, len(boxes)) if boxes[i].overlaps(boxes[j])
    ]


def test_a_long_chain_is_numbered_legibly_with_ticks():
    body = body_from_dict(_chain(120), max_modules=None)
    figure = draw_bodies([(body, "chain")])
    ((boxes, ax),) = _drawn(figure)
    numbers = [int(t.get_text()) for t in ax.texts]
    assert _overlapping(boxes) == []
    step = numbers[1] - numbers[0]
    assert step > 1 and f"every {step}th hinge numbered" in ax.get_title()
    assert numbers[0] == 0 and all(b - a == step for a, b in itertools.pairwise(numbers[:-1]))
    assert numbers[-1] == len(body.hinges) - 1  # the last hinge is numbered too
    assert "(drawn smaller)" in ax.get_title()  # 10 m does not fit the common scale's page
    ticks = ax.get_xticks()
    inches_per_m = ax.get_window_extent().width / figure.dpi / np.ptp(ax.get_xlim())
    assert (ticks[1] - ticks[0]) * inches_per_m >= 0.5  # tick labels do not run into each other


def test_bodies_share_one_scale_and_one_legend():
    bodies = [(standard_body("spider"), "spider"), (body_from_dict(_chain(25), max_modules=None), "chain")]
    figure = draw_bodies(bodies)
    scales = [ax.get_window_extent().width / np.ptp(ax.get_xlim()) for ax in figure.axes]
    assert scales[0] == pytest.approx(scales[1])
    assert scales[0] / figure.dpi >= MIN_SCALE - 1e-9
    (legend,) = figure.legends
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels[:3] == ["core", "brick", "active hinge (n: its oscillator)"] and len(labels) == 5
    assert figure.get_size_inches()[0] <= 11.0 + 1e-9
    for boxes, ax in _drawn(figure):
        assert _overlapping(boxes) == [] and ax.texts[0].get_text() == "0"


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(body_trees(max_modules=30))
def test_random_bodies_draw_without_overlapping_numbers(tree):
    try:
        body = body_from_dict(tree)
    except BodyError:
        return  # an invalid body file: its reading is tested elsewhere
    figure = draw_bodies([(body, "random"), (standard_body("gecko"), "gecko")])
    for boxes, ax in _drawn(figure):
        assert _overlapping(boxes) == []
        numbers = [int(t.get_text()) for t in ax.texts]
        assert numbers == sorted(set(numbers)) and all(0 <= n < 30 for n in numbers)
        assert len(ax.patches) > 0


def test_a_single_drawing_has_its_legend_beside_it(tmp_path):
    figure = draw_bodies([(standard_body("spider"), "spider")])
    ((_, ax),) = _drawn(figure)
    (legend,) = figure.legends
    assert legend.get_window_extent().x0 >= ax.get_window_extent().x1  # beside, not over the body
    out = tmp_path / "spider.png"
    save_body_drawing(standard_body("spider"), out, title="spider")
    assert out.stat().st_size > 10_000
