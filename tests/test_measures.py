"""Morphological measures: hand-worked bodies, the paper's published robots, invariances, the CLI."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.body import Body, BodyError
from morphevo.body.io import save_body, standard_body, standard_body_names
from morphevo.body.measures import (
    MEASURES,
    PAPER_MEASURES,
    attachment_lengths,
    compute_measures,
    minimal_surface,
)
from morphevo.body.modules import ActiveHinge, Brick, Core, Face, Module
from morphevo.cli import main

F, B, R, L = Face.FRONT, Face.BACK, Face.RIGHT, Face.LEFT
#: Grid size per axis: D and W swap under a quarter turn, everything else must not change.
AXIS_MEASURES = ("bounding_box_depth", "bounding_box_width")


def chain(length: int) -> Module | None:
    """``length`` hinges in a row (None for 0)."""
    module = None
    for _ in range(length):
        module = ActiveHinge(children={F: module} if module else {})
    return module


def chains(**lengths: int) -> Body:
    """A core with a straight hinge chain on each named face."""
    return Body(Core(children={Face[name.upper()]: chain(k) for name, k in lengths.items() if k}))


def check(measures: dict[str, float], expected: dict[str, float]) -> None:
    for name, value in expected.items():
        assert measures[name] == pytest.approx(value, rel=1e-12, abs=1e-12), name


# --- the paper's published robots (values copied from reference/paper-data/*_0_input_*.csv) ------------

#: Robots whose body the published measures pin down: hinge-only chains (joint_brick_ratio 1) whose
#: lengths follow from attachment_length_* and whose layout from coverage (D x W). Columns: PAPER_MEASURES.
PUBLISHED_ROWS = """
20339 1.0 1.0 0 1.0 1.5142857142857142 1.5142857142857142 0.3125 0.0 0.3893129770992366
67781 0.7586206896551724 0.5 0.5555555555555556 1.0 1.9142857142857144 1.9142857142857144 0.3125 0.0 0.3893129770992366
11297 0.7586206896551724 0.5 0.5555555555555556 1.0 1.4186813186813187 1.4186813186813187 0.12 0.0 0.17894736842105263
20334 0.4827586206896552 0.25 0.5782732917920385 1.0 2.038095238095238 2.038095238095238 0.09803921568627451 1.0 0.1495601173020528
"""  # noqa: E501
PUBLISHED = {
    row.split()[0]: [float(v) for v in row.split()[1:]] for row in PUBLISHED_ROWS.strip().splitlines()
}
PUBLISHED_BODIES = {
    "20339": chains(front=29),
    "67781": chains(front=22, back=7),
    "11297": chains(front=22, right=7),
    "20334": chains(front=14, back=1, right=13, left=1),
}


@pytest.mark.parametrize("robot", sorted(PUBLISHED))
def test_published_robots_are_reproduced(robot):
    body = PUBLISHED_BODIES[robot]
    assert body.num_modules == 30  # 29 modules below the core: within the 30-module limit
    check(compute_measures(body), dict(zip(PAPER_MEASURES, PUBLISHED[robot], strict=True)))


def test_worked_example_by_hand():
    """Robot 20339: 29 hinges on FRONT, n = 30, grid 32 x 3 (docs/paper-notes.md section 7)."""
    measures = compute_measures(chains(front=29))
    # Symmetry: horizontal mirror 6/6 (the chain lies on its axis); the other three mirrors each match
    # only the core's 6 off-axis cells out of 6 + 29.
    check(
        measures,
        {
            "symmetry_incl_sum": 1 + 3 * 6 / 35,
            "symmetry_excl_sum": 1 + 3 * 6 / 35,
            "coverage": 30 / (32 * 3),
            "surface": (2 * 38 + 26) / (2 * (96 + 32 + 3)),  # 38 cells as 6 x 6 + 2: perimeter 26
            # exposed sides: the core's 12 less the one the chain covers, 2 per hinge, 1 at the tip
            "surface_exposed": 102 / (2 * 38 + (12 - 1) + 2 * 29 + 1),
            "num_modules": 30,
            "num_hinges": 29,
            "num_bricks": 0,
            "bounding_box_depth": 32,
            "bounding_box_width": 3,
            "proportion": 3 / 32,
        },
    )


# --- hand-built bodies --------------------------------------------------------------------------------


def test_lone_core():
    check(
        compute_measures(Body(Core())),
        {
            "attachment_length_max": 0,
            "attachment_length_mean": 0,
            "attachment_length_std": 0,
            "joint_brick_ratio": 0,
            "symmetry_incl_sum": 4,
            "symmetry_excl_sum": 4,
            "coverage": 1 / 9,
            "branching": 0,
            "surface": 1,
            "surface_exposed": 1,
            "num_modules": 1,
            "num_bricks": 0,
            "num_hinges": 0,
            "bounding_box_depth": 3,
            "bounding_box_width": 3,
            "proportion": 1,
        },
    )


def test_all_four_core_faces_used():
    """Brick on FRONT and LEFT, a hinge on BACK, two hinges on RIGHT (+y): cells worked out by hand."""
    body = Body(Core(children={F: Brick(), B: ActiveHinge(), R: chain(2), L: Brick()}))
    assert {p.cell for p in body.placements[1:]} == {(2, 0), (-2, 0), (0, 2), (0, 3), (0, -2)}
    assert sorted(attachment_lengths(body)) == [1, 1, 1, 2]
    check(
        compute_measures(body),
        {
            "attachment_length_max": 2 / 5,
            "attachment_length_mean": 5 / 4 / 5,
            "attachment_length_std": 1.0,  # [2, 1, 1, 1] is itself the most uneven spread [n - k, 1, 1, 1]
            "joint_brick_ratio": ((3 - 2) / 5 + 1) / 2,
            # main diagonal, anti-diagonal, horizontal, vertical: (matched cells) / (cells off the axis)
            "symmetry_incl_sum": 6 / 11 + 10 / 11 + 6 / 9 + 6 / 8,
            "symmetry_excl_sum": 10 / 11 + 10 / 11 + 8 / 9 + 8 / 8,
            "coverage": 6 / (5 * 6),
            "branching": 1 / min((6 - 2) // 3, 1 + 2),  # only the core is fully used
            "surface": (28 + 16) / (2 * (30 + 5 + 6)),
            "surface_exposed": 44 / (28 + 8 + 3 + 3 + 2 + 3 + 3),
            "bounding_box_depth": 5,
            "bounding_box_width": 6,
            "proportion": 5 / 6,
        },
    )


def test_brick_with_all_three_slots_used():
    """FRONT brick with a hinge ahead, a brick on its RIGHT and a hinge on its LEFT: a 5 x 3 block less
    two corners, which is as square as 13 cells get."""
    body = Body(Core(children={F: Brick(children={F: ActiveHinge(), R: Brick(), L: ActiveHinge()})}))
    assert [p.cell for p in body.placements[1:]] == [(2, 0), (3, 0), (2, 1), (2, -1)]
    check(
        compute_measures(body),
        {
            "attachment_length_max": 2 / 4,
            "attachment_length_mean": 2 / 4,
            "attachment_length_std": 0,  # one face used
            "joint_brick_ratio": 0.5,
            "symmetry_incl_sum": 6 / 10 + 6 / 10 + 6 / 8 + 6 / 10,
            "symmetry_excl_sum": 6 / 10 + 6 / 10 + 8 / 8 + 6 / 10,
            "coverage": 5 / 15,
            "branching": 1 / min((5 - 2) // 3, 1 + 2),
            "surface": 42 / (2 * (15 + 5 + 3)),
            "surface_exposed": 1.0,
            "num_bricks": 2,
            "num_hinges": 2,
            "proportion": 3 / 5,
        },
    )


def test_branching_below_five_modules():
    """The divisor floor((n - 2) / 3) is 0 below n = 5 (where nothing can be fully used): branching 0."""
    body = Body(Core(children={F: Brick(children={F: Brick(), R: Brick(), L: ActiveHinge()})}))
    assert body.num_modules == 5 and compute_measures(body)["branching"] == 1.0
    assert compute_measures(Body(Core(children={F: Brick(), B: Brick(), R: Brick()})))["branching"] == 0.0


def test_attachment_length_is_the_longest_chain_not_the_subtree_size():
    body = Body(Core(children={F: Brick(children={R: chain(3), L: chain(1)}), B: chain(2)}))
    assert body.num_modules == 8 and sorted(attachment_lengths(body)) == [2, 4]
    # std([4, 2]) = 1 over std([n - k, 1]) = std([6, 1]) = 2.5
    check(compute_measures(body), {"attachment_length_max": 4 / 7, "attachment_length_std": 1 / 2.5})


@pytest.mark.parametrize("cells", range(1, 200))
def test_minimal_surface_is_the_best_rectangle(cells):
    # N cells in a rows of ceil(N / a) (last row short) have perimeter 2 (a + ceil(N / a)).
    best = min(2 * (a + -(-cells // a)) for a in range(1, cells + 1))
    assert minimal_surface(cells) == 2 * cells + best


def test_compute_measures_order_and_names():
    measures = compute_measures(standard_body("spider"))
    assert list(measures) == list(MEASURES)
    assert tuple(measures)[: len(PAPER_MEASURES)] == PAPER_MEASURES
    assert all(isinstance(v, float) for v in measures.values())


# --- invariance under a quarter turn and a mirror -------------------------------------------------------

NEXT_FACE = {F: R, R: B, B: L, L: F}
MIRROR_FACE = {F: F, B: B, R: L, L: R}


def copy_module(module: Module, faces: dict[Face, Face] | None = None, mirror: bool = False) -> Module:
    """A deep copy; ``mirror`` swaps LEFT and RIGHT everywhere and negates rotations."""
    swap = MIRROR_FACE if mirror else {f: f for f in Face}
    rotation = (-module.rotation) % 360 if mirror else module.rotation
    children = {swap[f]: copy_module(c, mirror=mirror) for f, c in module.children.items()}
    if faces:
        children = {faces[f]: c for f, c in children.items()}
    return type(module)(rotation=rotation, children=children)


def rotated(body: Body) -> Body:
    """The body turned 90 degrees about the core: each core subtree moves to the next face."""
    return Body(copy_module(body.core, faces=NEXT_FACE))


def mirrored(body: Body) -> Body:
    return Body(copy_module(body.core, mirror=True))


def assert_invariant(body: Body) -> None:
    measures = compute_measures(body)
    turned, flipped = rotated(body), mirrored(body)
    assert set(turned.cells()) == {(-y, x) for x, y in body.cells()}
    assert set(flipped.cells()) == {(x, -y) for x, y in body.cells()}
    turned_measures, flipped_measures = compute_measures(turned), compute_measures(flipped)
    for name, value in measures.items():
        assert flipped_measures[name] == pytest.approx(value, rel=1e-12), name
        if name not in AXIS_MEASURES:
            assert turned_measures[name] == pytest.approx(value, rel=1e-12), name
    assert turned_measures["bounding_box_depth"] == measures["bounding_box_width"]
    assert turned_measures["bounding_box_width"] == measures["bounding_box_depth"]


@pytest.mark.parametrize("name", standard_body_names())
def test_standard_bodies_invariant(name):
    assert_invariant(standard_body(name))


def test_hand_bodies_invariant():
    assert_invariant(Body(Core(children={F: Brick(), B: ActiveHinge(), R: chain(2), L: Brick()})))
    assert_invariant(Body(Core(children={F: Brick(rotation=180, children={R: chain(2), L: Brick()})})))


@st.composite
def random_bodies(draw) -> Body:
    """Valid bodies grown one module at a time; a module that overlaps, leaves the plane or passes the
    module limit is taken back."""
    core = Core()
    modules: list[Module] = [core]
    steps = st.tuples(
        st.integers(0, 1000), st.integers(0, 3), st.booleans(), st.sampled_from((0, 90, 180, 270))
    )
    count = draw(st.integers(0, 60))
    for pick, face_pick, is_brick, rotation in draw(st.lists(steps, min_size=count, max_size=count)):
        parent = modules[pick % len(modules)]
        free = [f for f in parent.FACES if f not in parent.children]
        if not free:
            continue
        face = free[face_pick % len(free)]
        child = (Brick if is_brick else ActiveHinge)(rotation=rotation)
        parent.children[face] = child
        try:
            Body(core)
        except BodyError:
            del parent.children[face]
            continue
        modules.append(child)
    return Body(core)


def subtree_depth(module: Module) -> int:
    return 1 + max((subtree_depth(c) for c in module.children.values()), default=0)


@settings(max_examples=60, deadline=None)
@given(random_bodies())
def test_random_bodies_in_range_and_invariant(body):
    m = compute_measures(body)
    assert all(math.isfinite(v) for v in m.values())
    n = body.num_modules
    assert m["num_modules"] == n == 1 + m["num_bricks"] + m["num_hinges"]
    depths = [subtree_depth(c) for c in body.core.children.values()]
    assert m["attachment_length_max"] * (n - 1) == pytest.approx(max(depths, default=0))
    assert 0 <= m["attachment_length_mean"] <= m["attachment_length_max"] <= 1
    for name in ("attachment_length_std", "joint_brick_ratio", "branching"):
        assert 0 <= m[name] <= 1, name
    for name in ("coverage", "surface", "surface_exposed", "proportion"):
        assert 0 < m[name] <= 1, name
    assert 0 < m["symmetry_incl_sum"] <= m["symmetry_excl_sum"] <= 4
    assert m["coverage"] * m["bounding_box_depth"] * m["bounding_box_width"] == pytest.approx(n)
    assert_invariant(body)


# --- command line ------------------------------------------------------------------------------------


def test_cli_prints_measures_of_a_body_file(tmp_path, capsys):
    body = PUBLISHED_BODIES["20339"]
    path = tmp_path / "robot.json"
    save_body(body, path)
    assert main(["measures", str(path)]) == 0
    assert json.loads(capsys.readouterr().out) == compute_measures(body)
    assert main(["measures", "--paper", str(path)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert tuple(printed) == PAPER_MEASURES and printed["surface"] == pytest.approx(0.3893129770992366)


def test_cli_standard_body(capsys):
    assert main(["measures", "spider"]) == 0
    assert json.loads(capsys.readouterr().out) == compute_measures(standard_body("spider"))


def test_cli_bad_body_file(tmp_path, capsys):
    path = tmp_path / "bad.json"
    path.write_text(
        '{"type": "core", "children": {"front": {"type": "brick", "rotation": 90, '
        '"children": {"right": {"type": "hinge"}}}}}'
    )
    assert main(["measures", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "bad.json" in err and "core/front/right" in err
    assert main(["measures", str(tmp_path / "missing.json")]) == 2
    assert "missing.json" in capsys.readouterr().err
