"""Body files: canonical text, round trips, standard bodies, and the messages for bad files."""

from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, given, settings

from morphevo.body.body import BodyError
from morphevo.body.io import (
    body_from_dict,
    body_from_json,
    body_to_dict,
    body_to_json,
    load_body,
    save_body,
    standard_body,
    standard_body_names,
)
from tests.conftest import body_trees


def test_the_paper_standard_bodies_are_shipped():
    assert {"snake", "spider", "gecko"} <= set(standard_body_names())


@pytest.mark.parametrize("name", standard_body_names())
def test_standard_body_files_are_canonical_and_round_trip(name, tmp_path):
    body = standard_body(name)
    path = tmp_path / f"{name}.json"
    save_body(body, path)
    assert load_body(path) == body
    assert body_to_json(load_body(path)) == path.read_text()
    assert load_body(name) == body


def test_a_hand_written_file_loads_and_saves_as_canonical_text():
    text = (
        '{"children": {"left": {"type": "brick"}, "front": {"type": "hinge", "rotation": 0}}, "type": "core"}'
    )
    body = body_from_json(text)
    canonical = body_to_json(body)
    assert canonical == body_to_json(body_from_json(canonical))
    assert body_from_json(canonical) == body
    data = json.loads(canonical)
    assert list(data["children"]) == ["front", "left"]  # face order
    assert "rotation" not in data["children"]["front"]  # rotation 0 is not written


def _core(**children) -> dict:
    return {"type": "core", "children": children}


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", r"body.json: not valid JSON"),
        (_core(front={"type": "wheel"}), r"core/front: unknown module type 'wheel'"),
        (_core(top={"type": "brick"}), r"core: a core has no face 'top'"),
        (
            _core(front={"type": "hinge", "children": {"left": {"type": "brick"}}}),
            r"core/front: a hinge has no face 'left'",
        ),
        (
            _core(
                front={
                    "type": "brick",
                    "children": {"right": {"type": "brick", "children": {"right": {"type": "brick"}}}},
                }
            ),
            r"core/front/right/right: brick overlaps core in grid cell \(1, 1\)",
        ),
        (
            _core(front={"type": "brick", "rotation": 90, "children": {"left": {"type": "hinge"}}}),
            r"core/front/left: hinge leaves the core's horizontal plane",
        ),
        (_core(front={"type": "brick", "rotation": 45}), r"core/front: rotation 45 is not one of"),
        ({"type": "core", "colour": "red"}, r"core: unknown key\(s\) \['colour'\]"),
        ({"type": "brick"}, r"core: the root module must be a core"),
        ([1, 2], r"core: a module must be a JSON object"),
    ],
)
def test_bad_files_are_refused_naming_the_file_the_module_and_the_problem(content, message, tmp_path):
    path = tmp_path / "body.json"
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    with pytest.raises(BodyError, match=message) as caught:
        load_body(path)
    assert str(caught.value).startswith(str(path))


def test_a_missing_file_names_the_standard_bodies():
    with pytest.raises(BodyError, match=r"cannot read body file.*standard bodies: .*spider"):
        load_body("no-such-body.json")
    with pytest.raises(BodyError, match="no standard body 'octopus'"):
        standard_body("octopus")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(body_trees())
def test_random_trees_load_or_are_refused_and_valid_ones_round_trip(tree):
    try:
        body = body_from_dict(tree)
    except BodyError as exc:
        assert str(exc).startswith("core"), "the message names the module"
        return
    assert body_from_dict(body_to_dict(body)) == body
    assert body_to_json(body_from_json(body_to_json(body))) == body_to_json(body)
