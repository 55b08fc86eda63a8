"""The straightened readings of judge --part sprung: a reading's forward times version 6's factor,
`sin θ / θ` with θ = turn / the 70 mm track, ranked against the physics walks."""

from __future__ import annotations

import math

import pytest

from gaitd_physics.contacts import TransitWalk
from gaitd_physics.judge import MOVES, _sprung_figures, track_width_u
from gaitd_physics.stats import spearman


def test_the_track_is_the_70_mm_one() -> None:
    assert track_width_u(6) == pytest.approx(700 / 3)
    assert track_width_u(8) == pytest.approx(700 / 3)


def test_straightened_fitness_is_forward_times_sin_theta_over_theta() -> None:
    track = track_width_u(6)
    walk = TransitWalk(forward=4.2, turn=98.0)
    theta = 98.0 / track
    assert walk.straight_forward(MOVES, track) == pytest.approx(4.2 * math.sin(theta) / theta)
    assert TransitWalk(forward=4.2, turn=0.0).straight_forward(MOVES, track) == 4.2
    # The factor is even in the turn.
    assert TransitWalk(forward=4.2, turn=-98.0).straight_forward(MOVES, track) == (
        walk.straight_forward(MOVES, track)
    )


def test_the_straightened_reading_ranks_by_its_own_fitness() -> None:
    # Twelve gaits: forward falls with the index, but the turn grows faster on the even ones, so
    # straightened they rank differently; physics walks them in the straightened order.
    track = track_width_u(6)
    walks = [
        TransitWalk(forward=5.0 - 0.1 * i, turn=(60.0 * i if i % 2 == 0 else 0.0))
        for i in range(12)
    ]
    straight = [
        w.forward * math.sin(w.turn / track) / (w.turn / track) if w.turn else w.forward
        for w in walks
    ]
    points = [
        {"mm_s": 10.0 * s, "heading_deg": -w.turn} for s, w in zip(straight, walks, strict=True)
    ]
    out = _sprung_figures("sprung", walks, points, track)
    assert set(out) == {"sprung", "sprung_straight"}
    assert out["sprung_straight"]["all"] == pytest.approx(1.0)
    assert out["sprung_straight"]["top"] == pytest.approx(1.0)
    assert out["sprung"]["all"] == pytest.approx(
        spearman([w.forward for w in walks], [p["mm_s"] for p in points])
    )
    assert out["sprung"]["all"] < 1.0
    # The top tenth (at least five gaits) is each reading's own: by forward, gaits 0-4.
    top = [0, 1, 2, 3, 4]
    assert out["sprung"]["top"] == pytest.approx(
        spearman([walks[i].forward for i in top], [points[i]["mm_s"] for i in top])
    )
    # The turn against the heading does not change with the factor.
    assert out["sprung"]["heading"] == out["sprung_straight"]["heading"] == pytest.approx(-1.0)
