"""tests/reference_model/model.py, the independent reading of docs/model.md: model version 6's
straightening factor and total (section 17), against the page's worked examples."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from gaitd_physics.judge import load_reference_model

REPO = Path(__file__).resolve().parents[2]
model = load_reference_model(REPO)

W = 196_000_000_000
Q = 2**40
TICKS_PER_U = 840_000_000


def test_the_page_constants():
    assert model.TRACK_WIDTH_TICKS == W
    assert model.FACTOR_ONE == Q
    # 700/3 u in ticks.
    assert W * 3 == 700 * TICKS_PER_U


def test_a_straight_walk_keeps_its_total():
    assert model.straightening_factor(0) == Q
    assert model.straightened_total(420_000_000_000, 0) == 420_000_000_000
    assert model.straightened_total(-7, 0) == -7


def test_the_worked_example():
    # theta = 0.5 rad: P = 0.9588477.
    assert model.straightening_factor(98_000_000_000) == 1_054_264_235_686
    total = model.straightened_total(420_000_000_000, 98_000_000_000)
    assert total == 402_716_049_383
    # Section 7's fitness over 100 moves (840000000 ticks a u): S is 5.0 u a move, and the
    # straightened total 4.794239 (the page's "4.2 u per move" and "4.027160" take 10^9 ticks
    # a u).
    assert f"{420_000_000_000 / (100 * TICKS_PER_U):.6f}" == "5.000000"
    assert f"{total / (100 * TICKS_PER_U):.6f}" == "4.794239"


@pytest.mark.parametrize("turn", [1, 3, 1000, 98_000_000_000, 196_000_000_000, 3 * W - 1, 10**15])
def test_the_factor_is_symmetric_in_the_turn(turn):
    assert model.straightening_factor(-turn) == model.straightening_factor(turn)
    s = 123_456_789_012
    assert model.straightened_total(s, -turn) == model.straightened_total(s, turn)
    assert model.straightened_total(-s, turn) == -model.straightened_total(s, turn)


@pytest.mark.parametrize("turn", [3 * W, 3 * W + 1, 4 * W, 10**20, 2**62])
def test_the_factor_is_zero_from_three_track_widths(turn):
    assert model.straightening_factor(turn) == 0
    assert model.straightening_factor(-turn) == 0
    assert model.straightened_total(10**12, turn) == 0


def test_the_factor_is_zero_from_the_root_of_the_pade_approximant():
    # 7 T^2 >= 60 W^2 from theta = sqrt(60 / 7) = 2.93 rad, below 3 W.
    root = math.isqrt(60 * W * W // 7)
    while 7 * root * root < 60 * W * W:
        root += 1
    assert root < 3 * W
    assert model.straightening_factor(root) == 0
    assert model.straightening_factor(root - 1) >= 0
    assert model.straightening_factor(root - W // 100) > 0


def test_the_factor_rounds_half_up_and_falls_with_the_turn():
    previous = Q
    for step in range(1, 300):
        turn = step * W // 100
        f = model.straightening_factor(turn)
        num, den = 60 * W * W - 7 * turn * turn, 60 * W * W + 3 * turn * turn
        # Q x P(T) rounded half up: |F - Q P| <= 1/2.
        assert abs(2 * (f * den - Q * num)) <= den or num <= 0
        assert 0 <= f <= previous
        previous = f


# The page: "within 4e-6 of sin(theta) / theta at 0.5 rad, 2e-4 at 1 rad" (2.01e-4 there).
@pytest.mark.parametrize(("theta", "within"), [(0.5, 4e-6), (1.0, 2.05e-4)])
def test_the_factor_is_close_to_sin_theta_over_theta(theta, within):
    f = model.straightening_factor(round(theta * W)) / Q
    assert abs(f - math.sin(theta) / theta) < within


def _gait(text: str) -> object:
    return model.parse_gait(text)


TRIPOD = "\n".join(["-1", *["100101101001"] * 2, *["011010010110"] * 2]) + "\n"


def test_the_tripod_walks_straight_under_version_6():
    caps = model.default_capabilities(6)
    v5 = model.evaluate(_gait(TRIPOD), caps, 100, model="v5")
    v6 = model.evaluate(_gait(TRIPOD), caps, 100, model="v6")
    assert v6["fitness_6"] == "5.100000"
    assert v6["turn"] == 0
    assert v6["ticks"] == v5["ticks"]


def test_version_6_moves_are_version_5_moves_and_only_the_total_turns():
    # Section 16's example: rear-left leg 5 jammed up, leg 2 pulling back 10 u from back = 0,
    # then a gait that keeps pulling one side.
    caps = model.parse_capabilities("legs = 6\n[leg.5]\nmax_down = 10\n", 6)
    text = "-1\n" + "000010000000\n" + "000000000000\n" + "010000000010\n"
    gait = _gait(text)
    v5 = model.evaluate(gait, caps, 30, trace=True, model="v5")
    v6 = model.evaluate(gait, caps, 30, trace=True, model="v6")
    assert [m["score"] for m in v6["trace"]] == [m["score"] for m in v5["trace"]]
    turn_ticks = 0
    for old, new in zip(v5["trace"], v6["trace"], strict=True):
        # Ten tenths, each rounded by at most half a tick.
        assert abs(new["turn"] - old["turn"]) * TICKS_PER_U <= 5 + 1e-6
        ticks = round(new["turn"] * TICKS_PER_U)
        assert new["turn"] == ticks / TICKS_PER_U
        turn_ticks += ticks
    assert turn_ticks != 0
    assert v6["turn"] == turn_ticks / TICKS_PER_U
    assert v6["ticks"] == model.straightened_total(v5["ticks"], turn_ticks)
    assert abs(v6["ticks"]) < abs(v5["ticks"])
