"""The search under the transit-plane rule (judge --part transit-adaptation): elitist and seeded."""

from __future__ import annotations

import random

from gaitd_physics.calibrate import nominal_capabilities
from gaitd_physics.contacts import transit_walk
from gaitd_physics.gait import Gait, reference_gaits
from gaitd_physics.judge import _transit_search


def test_the_search_keeps_its_best_seed_and_repeats_itself() -> None:
    caps = nominal_capabilities(6)
    references = reference_gaits(6)
    seeds = [references["tripod"], references["wave"], Gait(6, (), (0,))]
    best_seed = max(transit_walk(list(g.activations(100)), caps) for g in seeds)
    first = _transit_search(caps, seeds, 1, random.Random(7))
    again = _transit_search(caps, seeds, 1, random.Random(7))
    assert first[0] >= best_seed
    assert first[0] == transit_walk(list(first[1].activations(100)), caps)
    assert (first[0], first[1].start, first[1].iterative) == (
        again[0],
        again[1].start,
        again[1].iterative,
    )
