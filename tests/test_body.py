"""The body tree: depth-first placements and hinge order, grid cells, frames, and the bodies it refuses."""

from __future__ import annotations

import pytest

from morphevo.body.body import MAX_MODULES, Body, BodyError
from morphevo.body.io import standard_body
from morphevo.body.modules import BRICK_MASS, CORE_MASS, HINGE_MASS, ActiveHinge, Brick, Core, Face


def test_placements_are_depth_first_in_face_order_and_hinges_follow_them():
    core = Core(
        children={
            Face.LEFT: ActiveHinge(),
            Face.FRONT: Brick(children={Face.RIGHT: ActiveHinge(), Face.FRONT: ActiveHinge()}),
            Face.BACK: ActiveHinge(children={Face.FRONT: Brick()}),
        }
    )
    body = Body(core)
    assert [p.path for p in body.placements] == [
        "core",
        "core/front",
        "core/front/front",
        "core/front/right",
        "core/back",
        "core/back/front",
        "core/left",
    ]
    assert [h.path for h in body.hinges] == ["core/front/front", "core/front/right", "core/back", "core/left"]
    assert [p.parent for p in body.placements] == [None, 0, 1, 1, 0, 4, 0]
    assert body.children_of(1) == [2, 3]


def test_cells_are_two_steps_from_the_core_centre_then_one_step_per_module():
    body = Body(Core(children={Face.FRONT: Brick(children={Face.FRONT: Brick(), Face.RIGHT: Brick()})}))
    cells = {p.path: p.cell for p in body.placements}
    # FRONT is +x, RIGHT a quarter turn counter-clockwise of it (+y).
    assert cells == {
        "core": (0, 0),
        "core/front": (2, 0),
        "core/front/front": (3, 0),
        "core/front/right": (2, 1),
    }
    assert len(body.cells()) == 9 + 3


def test_mass_is_the_sum_of_the_modules():
    body = Body(Core(children={Face.FRONT: ActiveHinge(children={Face.FRONT: Brick()}), Face.BACK: Brick()}))
    assert body.mass == pytest.approx(CORE_MASS + HINGE_MASS + 2 * BRICK_MASS)


@pytest.mark.parametrize(("rotations", "in_plane"), [((0,), [False]), ((90,), [True]), ((180,), [False])])
def test_a_hinge_bends_in_the_plane_when_rotated_by_90_degrees(rotations, in_plane):
    body = Body(Core(children={Face.FRONT: ActiveHinge(rotation=rotations[0])}))
    assert [h.bends_in_plane for h in body.hinges] == in_plane


def test_rotations_accumulate_along_a_chain():
    snake = standard_body("snake")
    # The first hinge lifts; each further one is turned 90 degrees from its parent: in plane, lift, ...
    assert [h.bends_in_plane for h in snake.hinges] == [False, True, False, True, False, True, False, True]


def test_two_modules_in_one_cell_are_refused_naming_the_module_and_the_cell():
    # Front brick -> its right (2, 1) -> its right (1, 1) is inside the core's 3 x 3 cells.
    core = Core(children={Face.FRONT: Brick(children={Face.RIGHT: Brick(children={Face.RIGHT: Brick()})})})
    with pytest.raises(BodyError, match=r"core/front/right/right: brick overlaps core in grid cell \(1, 1\)"):
        Body(core)


def test_a_module_that_leaves_the_plane_is_refused():
    # A brick turned 90 degrees about its axis has its RIGHT face pointing up.
    core = Core(children={Face.FRONT: Brick(rotation=90, children={Face.RIGHT: Brick()})})
    with pytest.raises(BodyError, match="core/front/right: brick leaves the core's horizontal plane"):
        Body(core)


def test_a_face_the_module_does_not_have_is_refused():
    with pytest.raises(BodyError, match="core/front: a hinge has no right face"):
        Body(Core(children={Face.FRONT: ActiveHinge(children={Face.RIGHT: Brick()})}))


def test_a_second_core_a_non_core_root_and_odd_rotations_are_refused():
    with pytest.raises(BodyError, match="exactly one core"):
        Body(Core(children={Face.FRONT: Core()}))
    with pytest.raises(BodyError, match="root must be a core"):
        Body(Brick())
    with pytest.raises(BodyError, match="rotation 45 is not a multiple of 90"):
        Body(Core(children={Face.FRONT: ActiveHinge(rotation=45)}))


def test_more_modules_than_the_limit_are_refused():
    chain: Brick | None = None
    for _ in range(MAX_MODULES):
        chain = Brick(children={Face.FRONT: chain} if chain else {})
    with pytest.raises(BodyError, match=f"limit of {MAX_MODULES}"):
        Body(Core(children={Face.FRONT: chain}))
    assert Body(Core(children={Face.FRONT: chain}), max_modules=None).num_modules == MAX_MODULES + 1


def test_bodies_compare_by_their_tree():
    assert standard_body("gecko") == standard_body("gecko")
    assert standard_body("gecko") != standard_body("spider")
