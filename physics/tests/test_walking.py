"""The issue's walking tests: tripod and quadripod walk, the static gait does not; determinism."""

from conftest import evaluator

from gaitd_physics.gait import reference_gaits

TEN_SECONDS = 100  # moves of 100 ms


def test_tripod_walks_two_body_lengths_in_ten_seconds():
    outcome = evaluator(6).run(reference_gaits(6)["tripod"], TEN_SECONDS)
    assert outcome.body_lengths >= 2.0, outcome
    assert abs(outcome.heading_deg) < 10.0 and not outcome.fell


def test_quadripod_walks_two_body_lengths_in_ten_seconds():
    outcome = evaluator(8).run(reference_gaits(8)["quadripod (0,3,4,7)"], TEN_SECONDS)
    assert outcome.body_lengths >= 2.0, outcome
    assert abs(outcome.heading_deg) < 10.0 and not outcome.fell


def test_static_gait_goes_less_than_a_tenth_of_that():
    for legs in (6, 8):
        outcome = evaluator(legs).run(reference_gaits(legs)["static (all pull back)"], TEN_SECONDS)
        assert abs(outcome.body_lengths) < 0.2, outcome


def test_same_gait_same_result():
    gait = reference_gaits(6)["wave"]
    first = evaluator(6).run(gait, 30)
    evaluator(6).run(reference_gaits(6)["tripod"], 7)
    assert evaluator(6).run(gait, 30) == first


def test_a_run_in_tenths_is_the_same_run():
    gait = reference_gaits(6)["tripod"]
    whole = evaluator(6).run(gait, 12)
    outcome, moves = evaluator(6).run_in_tenths(gait, 12)
    assert outcome.distance_m == whole.distance_m
    assert outcome.heading_deg == whole.heading_deg
    assert len(moves) == 12 and all(len(move) == 10 for move in moves)
    turned = sum(tenth.yaw_deg for move in moves for tenth in move)
    assert abs(turned - whole.heading_deg) < 1e-9
    for move in moves:
        for tenth in move:
            assert len(tenth.shares) == 6
            assert all(share >= 0.0 for share in tenth.shares)
            assert sum(tenth.shares) == 0.0 or abs(sum(tenth.shares) - 1.0) < 1e-9
    # The tripod stands on three feet in mid-move: the two groups carry in turn.
    middle = [move[5].shares for move in moves[4:8]]
    carrying = [frozenset(leg for leg, share in enumerate(s) if share > 0.05) for s in middle]
    assert {len(feet) for feet in carrying} == {3}, carrying
