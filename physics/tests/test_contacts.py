"""The lowest-plane contact rule and the observed-contacts walk on hand-made cases."""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction

from gaitd_physics.calibrate import nominal_capabilities
from gaitd_physics.contacts import (
    observed_walk,
    plane_contacts,
    plane_walk,
    supporting_planes,
    transit_walk,
)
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


DEFAULTS = nominal_capabilities(1)[0]
# The tripod's two words: legs 0, 3, 4 lift and swing forward while 1, 2, 5 stay down and pull
# back, and the other way round.
TRIPOD_A, TRIPOD_B = 0b100101101001, 0b011010010110


def test_all_feet_down_move_the_body_with_their_stroke() -> None:
    all_back = sum(1 << (2 * leg + 1) for leg in range(6))
    assert transit_walk([all_back, all_back], [DEFAULTS] * 6) == 10.0
    # The stroke is spent: a third move adds nothing.
    assert transit_walk([all_back] * 3, [DEFAULTS] * 6) == 20.0 / 3


def test_a_switch_hands_the_body_over_when_the_feet_cross() -> None:
    # Steady moves push 10 u; at a switch the old group carries until the feet cross halfway
    # (dragging 5 u back as it swings forward) and the new one pushes 5 u after that.
    legs = [DEFAULTS] * 6
    assert transit_walk([TRIPOD_A, TRIPOD_A, TRIPOD_B, TRIPOD_B], legs) == 7.5
    # Switching every move leaves only the first move's push.
    assert transit_walk([TRIPOD_A, TRIPOD_B, TRIPOD_A, TRIPOD_B], legs) == 2.5


def test_quick_lifts_hand_over_early() -> None:
    # Lifts of a quarter move cross at an eighth: the middle of the first tenth is before it
    # (the old group drags 1 u), every later tenth after it (the new group pushes 9 u).
    quick = [replace(DEFAULTS, lift_time=0.25)] * 6
    assert transit_walk([TRIPOD_A, TRIPOD_A, TRIPOD_B, TRIPOD_B], quick) == 9.5


def test_the_body_tips_onto_feet_held_up() -> None:
    # Only the front pair down: the body pitches back onto the rear feet, whatever holds them up
    # (a lift, or a jammed lift wire as in gaitd's disabled leg).
    up, down = Fraction(10), Fraction(0)
    carried = frozenset.intersection(*supporting_planes((down, down, up, up, up, up)))
    assert carried == frozenset({0, 1, 4, 5})
    # A leg that never reaches the ground still pushes when the body rests on it: legs 2, 3, 5
    # lift and stay up, leg 4 is jammed up and pulls back, the front pair stays down. In the
    # first move the body rests on the front pair and leg 5, still rising; in the second it rests
    # on the front pair and both rear feet, and moves with the mean of those four: leg 4's 10 u
    # over four feet.
    jammed = replace(DEFAULTS, max_down=10.0)
    legs = [DEFAULTS] * 4 + [jammed, DEFAULTS]
    lift_2_3_5 = sum(1 << (2 * leg) for leg in (2, 3, 5))
    pull_4 = 1 << (2 * 4 + 1)
    assert transit_walk([lift_2_3_5 | pull_4] * 2, legs) == (0 + 10 / 4) / 2
    assert transit_walk([lift_2_3_5] * 2, legs) == 0.0


def test_a_diagonal_through_the_centre_carries_alone_or_half_the_time() -> None:
    # Legs 1-4 held up, legs 0 and 5 (a diagonal through the centre) down and pulling back. The
    # intersection reading (gaitd's model version 3) carries the body on the diagonal: 10 u. The
    # `avg` reading averages the three highest planes: tipped onto leg 1 or onto leg 4 ((10 + 10
    # + 0) / 3 each), or level on the diagonal alone (the level plane through feet 0 and 5, 10).
    from gaitd_physics.contacts import transit_moves

    lift_1_to_4 = sum(1 << (2 * leg) for leg in (1, 2, 3, 4))
    pull_0_5 = (1 << 1) | (1 << 11)
    words = [lift_1_to_4, lift_1_to_4 | pull_0_5]
    legs = [DEFAULTS] * 6
    assert [m for m, _ in transit_moves(words, legs)][1] == 10
    avg = [m for m, _ in transit_moves(words, legs, rule="avg")][1]
    assert avg == (Fraction(20, 3) * 2 + 10) / 3


def test_elastic_loads_are_the_equal_spring_shares() -> None:
    from gaitd_physics.contacts import elastic_loads

    # The tripod's lone middle foot carries half; six feet share alike.
    assert elastic_loads(frozenset({0, 3, 4}), 6) == {
        0: Fraction(1, 4),
        3: Fraction(1, 2),
        4: Fraction(1, 4),
    }
    assert elastic_loads(frozenset(range(6)), 6) == dict.fromkeys(range(6), Fraction(1, 6))
    # Five feet: the least-energy balance (gaitd's src/model/transit.rs tests the same values).
    assert elastic_loads(frozenset(range(5)), 6) == {
        0: Fraction(1, 15),
        1: Fraction(1, 5),
        2: Fraction(1, 6),
        3: Fraction(3, 10),
        4: Fraction(4, 15),
    }
    # A diagonal with two feet on one side of it carries alone; one side cannot hold the centre.
    assert elastic_loads(frozenset({0, 1, 2, 4}), 6) == {1: Fraction(1, 2), 4: Fraction(1, 2)}
    assert elastic_loads(frozenset({0, 2, 4}), 6) is None


def test_readings_of_tied_planes() -> None:
    import pytest

    from gaitd_physics.contacts import carriers

    tied = (frozenset({0, 1, 5}), frozenset({0, 4, 5}))
    assert carriers(tied, "inter") == [frozenset({0, 5})]
    assert carriers(tied, "union") == [frozenset({0, 1, 4, 5})]
    assert carriers(tied, "avg") == list(tied)
    assert carriers((frozenset({0, 1, 2, 4}), frozenset({1, 4, 5})), "most") == [
        frozenset({0, 1, 2, 4})
    ]
    with pytest.raises(ValueError, match="unknown reading"):
        carriers(tied, "median")


def test_the_elastic_walk_weighs_a_lone_pushing_foot_by_its_share() -> None:
    from gaitd_physics.contacts import transit_moves

    # Leg 5 never grounds; legs 0-4 carry with the shares above and only leg 3 pulls back 10 u.
    legs = nominal_capabilities(6)
    legs[5] = replace(legs[5], max_down=10.0)
    word = 1 << (2 * 3 + 1)
    assert [m for m, _ in transit_moves([word], legs)] == [2]
    assert [m for m, _ in transit_moves([word], legs, rule="elastic")] == [3]


def test_moving_footprints_are_the_physics_robots_feet() -> None:
    from gaitd_physics.contacts import HALF_UNIT_ALONG_U, RELAXED_AHEAD_U, moving_footprints
    from gaitd_physics.params import METRES_PER_UNIT, NOMINAL_CAPABILITIES, parameters

    for legs in (6, 8):
        # The model's body (docs/model.md section 16) is the robot's: half its segment spacing,
        # and the stroke centred on the segment.
        spacing_u = parameters(legs).segment_spacing / 2 / METRES_PER_UNIT
        assert abs(float(HALF_UNIT_ALONG_U[legs]) - spacing_u) < 1e-9
        assert RELAXED_AHEAD_U == NOMINAL_CAPABILITIES["max_back"] / 2
    # Mid-stroke every foot stands at its nominal place; all the way forward 0.3 half units ahead.
    assert moving_footprints([Fraction(10)] * 6)[0] == (2, 2)
    assert moving_footprints([Fraction(0)] * 6)[5] == (-2, Fraction(-2) + Fraction(3, 10))


def test_a_diagonal_behind_the_centre_tips_the_moving_body_forward() -> None:
    from gaitd_physics.contacts import elastic_loads, moving_footprints

    # Legs 1 and 4 down, the others lifted alike (gaitd's transit.rs has the same case).
    heights = tuple(Fraction(0 if leg in (1, 4) else 10) for leg in range(6))
    middle = moving_footprints([Fraction(10)] * 6)
    edge = supporting_planes(heights, footprints=middle)
    assert frozenset.intersection(*edge) == {1, 4}
    assert elastic_loads(frozenset({1, 4}), 6, middle) == {1: Fraction(1, 2), 4: Fraction(1, 2)}
    backs = [Fraction(15) if leg in (1, 4) else Fraction(10) for leg in range(6)]
    pushed = moving_footprints(backs)
    carrying = frozenset.intersection(*supporting_planes(heights, footprints=pushed))
    assert {1, 4} < carrying
    shares = elastic_loads(carrying, 6, pushed)
    assert shares is not None and sum(shares.values()) == 1
    assert sum(w * pushed[leg][1] for leg, w in shares.items()) == 0


def test_a_lone_pulling_foot_moves_the_body_by_its_share_where_it_stands() -> None:
    from gaitd_physics.contacts import transit_moves

    # docs/model.md section 16's example: leg 5 never grounds, legs 0-4 carry and only one of
    # them pulls back 10 u from the front of its stroke; the shares follow the moving footprints.
    legs = nominal_capabilities(6)
    legs[5] = replace(legs[5], max_down=10.0)
    expected = {0: 0.103380, 1: 1.773734, 2: 1.743116, 3: 3.293846, 4: 3.199702}
    for leg, body in expected.items():
        word = 1 << (2 * leg + 1)
        moved = [float(m) for m, _ in transit_moves([word], legs, rule="moving")]
        assert abs(moved[0] - body) < 5e-7, (leg, moved)


def test_a_compliant_contact_keeps_a_foot_that_has_just_left_the_plane() -> None:
    # Five feet down and leg 2 risen a little: rigid, it has let go; within the compliance it
    # still carries; risen past the compliance it has let go again.
    down = Fraction(0)
    just_risen = (down, down, Fraction(1, 2), down, down, down)
    rigid = frozenset.intersection(*supporting_planes(just_risen))
    assert 2 not in rigid
    compliant = frozenset.intersection(*supporting_planes(just_risen, compliance=Fraction(1)))
    assert compliant == rigid | {2}
    risen = (down, down, Fraction(3, 2), down, down, down)
    assert frozenset.intersection(*supporting_planes(risen, compliance=Fraction(1))) == rigid
    # No compliance is the rigid plane exactly.
    assert supporting_planes(just_risen, compliance=Fraction(0)) == supporting_planes(just_risen)


def nominal_footprints(legs: int) -> tuple[tuple[Fraction, Fraction], ...]:
    from gaitd_physics.contacts import foot

    return tuple((Fraction(x), Fraction(y)) for x, y in (foot(leg, legs) for leg in range(legs)))


def held(
    shares: dict[int, Fraction], footprints: tuple[tuple[Fraction, Fraction], ...]
) -> tuple[Fraction, Fraction, Fraction]:
    """The shares' sum and their moments about the centre of mass (the origin)."""
    return (
        sum(shares.values(), Fraction(0)),
        sum((w * footprints[leg][0] for leg, w in shares.items()), Fraction(0)),
        sum((w * footprints[leg][1] for leg, w in shares.items()), Fraction(0)),
    )


def test_level_feet_on_springs_share_alike_and_sink_alike() -> None:
    from gaitd_physics.contacts import spring_forces, spring_loads

    s = Fraction(18, 5)
    for legs in (6, 8):
        level = (Fraction(0),) * legs
        footprints = nominal_footprints(legs)
        assert spring_loads(level, footprints, s) == dict.fromkeys(range(legs), Fraction(1, legs))
        # Each of the n feet sinks s / n.
        assert spring_forces(level, footprints, s) == (s / legs,) * legs


def test_stiff_springs_carry_as_the_highest_plane_does() -> None:
    import random

    from gaitd_physics.contacts import elastic_loads, moving_footprints, spring_loads

    # As s -> 0 the body rests on the highest plane and the springs' shares become the elastic
    # shares of its feet; on fixed feet the forces grow in proportion to s, so for a small
    # enough s the shares are those exactly. Hand cases (a tripod, the front pair tipped onto
    # the rear feet, five feet, a diagonal through the centre), then random stances with the
    # feet where their strokes have carried them.
    tiny = Fraction(1, 10**6)
    up, down = Fraction(10), Fraction(0)
    cases = [
        (tuple(down if leg in (0, 3, 4) else up for leg in range(6)), nominal_footprints(6)),
        (tuple(down if leg in (0, 1) else up for leg in range(6)), nominal_footprints(6)),
        ((down,) * 5 + (up,), nominal_footprints(6)),
        (tuple(down if leg in (0, 5) else up for leg in range(6)), nominal_footprints(6)),
    ]
    rng = random.Random(14)
    heights = [Fraction(0), Fraction(0), Fraction(1, 2), Fraction(1), Fraction(5), Fraction(10)]
    backs = [Fraction(0), Fraction(5), Fraction(10), Fraction(25, 2), Fraction(20)]
    for legs in (6, 8):
        for _ in range(60):
            stance = tuple(rng.choice(heights) for _ in range(legs))
            cases.append((stance, moving_footprints([rng.choice(backs) for _ in range(legs)])))
    compared = 0
    for stance, footprints in cases:
        legs = len(stance)
        feet = frozenset.intersection(*supporting_planes(stance, footprints=footprints))
        elastic = elastic_loads(feet, legs, footprints)
        if elastic is None:
            continue
        sprung = spring_loads(stance, footprints, tiny)
        assert sprung is not None
        assert [sprung.get(leg, 0) for leg in range(legs)] == [
            elastic.get(leg, 0) for leg in range(legs)
        ], (stance, footprints)
        compared += 1
    assert compared >= 100
    # With the measured compliance the tripod's lifted feet, 10 u up, stay clear of the sunk
    # ground, so its shares are still the elastic ones.
    tripod = cases[0][0]
    assert spring_loads(tripod, nominal_footprints(6), Fraction(18, 5)) == elastic_loads(
        frozenset({0, 3, 4}), 6
    )


def test_the_springs_hold_the_body_exactly() -> None:
    import random

    from gaitd_physics.contacts import moving_footprints, spring_forces, spring_loads

    # Sum 1, no moment about the centre of mass, no share below 0, exactly, at the measured
    # compliances of the physics variants (0.9, 3.6 and 9.1 u); each force is its share of s.
    rng = random.Random(6)
    heights = [Fraction(0), Fraction(1, 2), Fraction(1), Fraction(2), Fraction(10)]
    for legs in (6, 8):
        for _ in range(40):
            stance = tuple(rng.choice(heights) for _ in range(legs))
            backs = [rng.choice([Fraction(0), Fraction(10), Fraction(20)]) for _ in range(legs)]
            footprints = moving_footprints(backs)
            for s in (Fraction(9, 10), Fraction(18, 5), Fraction(91, 10)):
                shares = spring_loads(stance, footprints, s)
                assert shares is not None
                assert held(shares, footprints) == (1, 0, 0)
                assert all(w > 0 for w in shares.values())
                forces = spring_forces(stance, footprints, s)
                assert forces is not None and sum(forces) == s
                assert all(forces[leg] == w * s for leg, w in shares.items())


def test_a_foot_above_the_sunk_ground_carries_nothing() -> None:
    from gaitd_physics.contacts import elastic_loads, spring_forces, spring_loads

    # Six level feet, then leg 2 raised by h: its share falls with h, graded, and is 0 once h
    # reaches the depth the other five sink the ground to under it; then the five carry their
    # elastic shares (level feet on equal springs share as the least-energy balance does).
    s = Fraction(18, 5)
    footprints = nominal_footprints(6)
    five = elastic_loads(frozenset({0, 1, 3, 4, 5}), 6)
    assert five is not None
    # The five's penetrations are affine in position (the ground is a plane), and leg 2 stands
    # midway between legs 0 and 4: the sunk ground reaches that deep under it.
    assert footprints[2] == tuple(
        (a + b) / 2 for a, b in zip(footprints[0], footprints[4], strict=True)
    )
    clear = (five[0] + five[4]) / 2 * s
    assert clear > 0
    previous = Fraction(1)
    for h in (Fraction(0), clear / 4, clear / 2, 3 * clear / 4):
        stance = tuple(h if leg == 2 else Fraction(0) for leg in range(6))
        shares = spring_loads(stance, footprints, s)
        assert shares is not None and 0 < shares[2] < previous
        previous = shares[2]
    for h in (clear, clear + Fraction(1, 1000), Fraction(10)):
        stance = tuple(h if leg == 2 else Fraction(0) for leg in range(6))
        assert spring_loads(stance, footprints, s) == five
        forces = spring_forces(stance, footprints, s)
        assert forces is not None and forces[2] == 0


def test_a_diagonal_through_the_centre_holds_the_sprung_body_alone() -> None:
    from gaitd_physics.contacts import spring_loads

    # Legs 0 and 5 down, the others 10 u up: the springs on the diagonal hold the weight with
    # no moment, and the body may tip either way about it without reaching another foot.
    stance = tuple(Fraction(0 if leg in (0, 5) else 10) for leg in range(6))
    assert spring_loads(stance, nominal_footprints(6), Fraction(18, 5)) == {
        0: Fraction(1, 2),
        5: Fraction(1, 2),
    }
    # Lifted only half a unit, the feet beside the diagonal are reached by the sunk ground and
    # share the weight.
    low = tuple(Fraction(0 if leg in (0, 5) else Fraction(1, 2)) for leg in range(6))
    shares = spring_loads(low, nominal_footprints(6), Fraction(18, 5))
    assert shares is not None and len(shares) > 2
    assert held(shares, nominal_footprints(6)) == (1, 0, 0)


def test_the_sprung_walk_needs_its_compliance_and_tends_to_the_moving_walk() -> None:
    import pytest

    from gaitd_physics.contacts import transit_trace

    legs = [DEFAULTS] * 6
    tripod = [TRIPOD_A, TRIPOD_A, TRIPOD_B, TRIPOD_B] * 3
    with pytest.raises(ValueError, match="spring_u"):
        transit_trace(tripod, legs, rule="sprung")
    moving = transit_trace(tripod, legs, rule="moving")
    stiff = transit_trace(tripod, legs, rule="sprung", spring_u=Fraction(1, 10**6))
    assert stiff == moving
    # Measured springs keep the feet being left carrying early in a switch's move, so the body
    # drags back a little more there than the rigid plane says.
    sprung = transit_trace(tripod, legs, rule="sprung", spring_u=Fraction(18, 5))
    assert sprung.forward < moving.forward
