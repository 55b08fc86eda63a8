"""The lowest-plane contact rule and the observed-contacts walk on hand-made cases."""

from __future__ import annotations

from gaitd_physics.contacts import observed_walk, plane_contacts, plane_walk
from gaitd_physics.gait import Gait


def mask(*legs: int) -> int:
    return sum(1 << leg for leg in legs)


def test_a_stable_stance_rests_on_its_own_feet() -> None:
    tripod = mask(0, 3, 4)
    assert plane_contacts(tripod, 6, "inter") == (frozenset({0, 3, 4}),)


def test_the_front_pair_alone_tips_onto_the_rear_feet() -> None:
    # The centre lies behind the front pair: the body pitches back until the lifted rear feet,
    # farther from the front axis than the middle ones, touch.
    assert plane_contacts(mask(0, 1), 6, "inter") == (frozenset({0, 1, 4, 5}),)


def test_an_edge_through_the_centre_carries_the_body_alone() -> None:
    # Middle pair and one rear foot: the centre is on the middle pair's line, so every plane
    # through it is as high, and only the middle feet are common to all of them.
    assert plane_contacts(mask(2, 3, 5), 6, "inter") == (frozenset({2, 3}),)
    both_sides = plane_contacts(mask(2, 3, 5), 6, "avg")
    assert frozenset({2, 3, 5}) in both_sides and len(both_sides) >= 2


def test_observed_walk_moves_with_the_feet_that_touch() -> None:
    # One leg pulls back 10 u in a move while it is the only foot down: the body moves 10 u.
    pull_leg_0 = 0b10
    samples = [frozenset({0})] * 10
    assert observed_walk([(pull_leg_0, samples)], 6) == 10.0
    # The same move with no foot down does not move the body.
    assert observed_walk([(pull_leg_0, [frozenset()] * 10)], 6) == 0.0


def test_the_tripod_walks_under_the_plane_rule() -> None:
    a, b = 0b100101101001, 0b011010010110
    tripod = Gait(6, (), (a, a, b, b))
    one_move_phases = Gait(6, (), (a, b))
    assert plane_walk(tripod, "inter") > plane_walk(one_move_phases, "inter")
