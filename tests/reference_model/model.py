#!/usr/bin/env python3
"""Independent reimplementation of the gaitd walking model, written from docs/model.md alone.

It exists to check that the page is complete and exact: tests/independent_model.rs runs it
next to `gaitd evaluate` on many gaits and capability files and compares the fitness.
Standard library only (Python 3.11+); all arithmetic on lengths and scores is exact.

Usage: model.py GAIT_FILE... [--capabilities FILE] [--moves N] [--json] [--trace]
                [--model v2|v3|v4|v5|v6|paper] [--stability standard|spread]
With one gait file it prints `fitness X` (six decimals); with several, one line per file,
`PATH<TAB>fitness X`, or one JSON object per line with --json (with `ticks`, the exact total the
fitness is taken of, and `turn`, the turning push in u).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import tomllib
from dataclasses import dataclass
from fractions import Fraction
from functools import cache

# docs/model.md section 3: defaults, in model units (u).
CAPABILITY_FIELDS = (
    "max_up",
    "max_down",
    "max_back",
    "vertical_rate",
    "horizontal_rate",
    "lift_time",
)
DEFAULTS = {
    "max_up": 10,
    "max_down": 0,
    "max_back": 20,
    "vertical_rate": 10,
    "horizontal_rate": 10,
    "lift_time": 1,
}
QUANTA_PER_UNIT = 1000
# Section 4: 840000 x score (in quanta) is a whole number of ticks.
TICKS_PER_QUANTUM = 840000
# Sections 14 to 17: the versions that score a move from its tenths on the transit plane.
TRANSIT_MODELS = ("v3", "v4", "v5", "v6")
# Section 16: the versions whose footprints move with the strokes.
MOVING_MODELS = ("v5", "v6")


class ModelError(Exception):
    pass


# ---------------------------------------------------------------- gait (Figure 4 text)


@dataclass(frozen=True)
class Gait:
    legs: int
    start: list[int]
    iterative: list[int]


def parse_activation(line: str, line_number: int) -> tuple[int, int]:
    """One Figure 4 line: 2n characters 0/1, spaces optional; character i is bit i."""
    tokens = line.split()
    bits = "".join(tokens)
    if any(c not in "01" for c in bits):
        raise ModelError(
            f"line {line_number}: activation {line!r} contains something other than 0/1"
        )
    if len(bits) not in (12, 16):
        raise ModelError(
            f"line {line_number}: activation has {len(bits)} bits, expected 12 or 16"
        )
    word = sum(1 << i for i, c in enumerate(bits) if c == "1")
    return len(bits) // 2, word


def parse_gait(text: str) -> Gait:
    start: list[int] = []
    iterative: list[int] = []
    section = start
    separators = 0
    legs = None
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line == "-1":
            separators += 1
            if separators > 1:
                raise ModelError(f"line {number}: a second -1 separator")
            section = iterative
            continue
        line_legs, word = parse_activation(line, number)
        if legs is not None and line_legs != legs:
            raise ModelError(
                f"line {number}: {line_legs} legs, earlier lines had {legs}"
            )
        legs = line_legs
        section.append(word)
    if separators == 0:
        raise ModelError("no -1 line between the start and the iterative section")
    if not iterative:
        raise ModelError("the iterative section is empty")
    return Gait(legs, start, iterative)


# ---------------------------------------------------------------- capabilities


@dataclass(frozen=True)
class Leg:
    """One leg's capabilities in quanta (section 3, fixed point)."""

    max_up: int
    max_down: int
    max_back: int
    vertical_rate: int
    horizontal_rate: int
    lift_time: int  # thousandths of a move


def round_half_away(value: Fraction) -> int:
    magnitude = math.floor(abs(value) + Fraction(1, 2))
    return magnitude if value >= 0 else -magnitude


def to_quanta(value: float) -> int:
    # The page says "rounded to the nearest milli-unit (round half away from zero)". Whether
    # that rounds the exact double, the decimal text, or the double product value * 1000 is
    # not said; gaitd rounds the double product (1.0005 -> 1001, 4.0005 -> 4000), so do that.
    return round_half_away(Fraction(float(value) * QUANTA_PER_UNIT))


def validate(leg: int, values: dict[str, float]) -> None:
    for field in CAPABILITY_FIELDS:
        v = values[field]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ModelError(f"leg {leg} {field} is {v!r}, expected a number")
        if not math.isfinite(v):
            raise ModelError(f"leg {leg} {field} is {v}, expected a finite number")
        if abs(v) > 1000:
            raise ModelError(
                f"leg {leg} {field} is {v}, expected at most 1000 in magnitude"
            )
    for field in ("max_back", "vertical_rate", "horizontal_rate", "lift_time"):
        if values[field] < 0:
            raise ModelError(
                f"leg {leg} {field} is {values[field]}, expected at least 0"
            )
    if values["max_down"] > values["max_up"]:
        raise ModelError(
            f"leg {leg} max_down {values['max_down']} is above max_up {values['max_up']}"
        )


def legs_from_values(per_leg: list[dict[str, float]]) -> list[Leg]:
    result = []
    for leg, values in enumerate(per_leg):
        validate(leg, values)
        result.append(Leg(**{f: to_quanta(values[f]) for f in CAPABILITY_FIELDS}))
    return result


def default_capabilities(legs: int) -> list[Leg]:
    return legs_from_values([dict(DEFAULTS) for _ in range(legs)])


def parse_capabilities(text: str, gait_legs: int) -> list[Leg]:
    raw = tomllib.loads(text)
    unknown = set(raw) - {"legs", "all", "leg"}
    if unknown:
        raise ModelError(f"unknown keys {sorted(unknown)}")
    legs = raw.get("legs")
    if legs not in (6, 8):
        raise ModelError(f"legs is {legs!r}, expected 6 or 8")
    if legs != gait_legs:
        raise ModelError(
            f"capability file is for {legs} legs, the gait for {gait_legs}"
        )

    def fields(table: dict, where: str) -> dict:
        bad = set(table) - set(CAPABILITY_FIELDS)
        if bad:
            raise ModelError(f"[{where}]: unknown fields {sorted(bad)}")
        return table

    common = fields(raw.get("all", {}), "all")
    per_leg = [dict(DEFAULTS, **common) for _ in range(legs)]
    for key, table in raw.get("leg", {}).items():
        if not key.isdigit() or int(key) >= legs:
            raise ModelError(
                f"unknown leg {key}: a {legs}-legged robot has legs 0 to {legs - 1}"
            )
        per_leg[int(key)].update(fields(table, f"leg.{key}"))
    return legs_from_values(per_leg)


# ---------------------------------------------------------------- body plan and stances


def foot(leg: int, legs: int) -> tuple[int, int]:
    """Nominal foot position in half body-units (section 1)."""
    segments = legs // 2
    s = leg // 2
    return (2 if leg % 2 == 0 else -2, (segments - 1) - 2 * s)


def bank(leg: int) -> int:
    """Section 5's bank indicator, +1 right (even legs) and -1 left: also section 16's side sign."""
    return 1 if leg % 2 == 0 else -1


def pitch(leg: int, legs: int) -> int:
    y = foot(leg, legs)[1]
    return y // 2 if legs == 6 else y


def cross(o: tuple[int, int], a: tuple[int, int], b: tuple[int, int]) -> int:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_hull(points: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Andrew's monotone chain, counter-clockwise, collinear points dropped."""
    pts = sorted(set(points))
    if len(pts) < 3:
        return pts
    lower: list[tuple[int, int]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[int, int]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


@dataclass(frozen=True)
class StanceFacts:
    stable: bool
    margin: float  # body units, 0 when unstable
    bank_sum: int
    pitch_sum: int
    balanced_pair: bool


@cache
def stance_facts(stance: int, legs: int) -> StanceFacts:
    grounded = [leg for leg in range(legs) if stance >> leg & 1]
    hull = convex_hull([foot(leg, legs) for leg in grounded])
    origin = (0, 0)
    stable = len(hull) >= 3 and all(
        cross(hull[i], hull[(i + 1) % len(hull)], origin) > 0 for i in range(len(hull))
    )
    margin = 0.0
    if stable:
        margin = min(
            cross(a, b, origin) / math.hypot(b[0] - a[0], b[1] - a[1]) / 2
            for a, b in zip(hull, hull[1:] + hull[:1])
        )
    balanced = any(
        stance >> leg & 1 and stance >> (legs - 1 - leg) & 1 for leg in range(legs)
    )
    return StanceFacts(
        stable,
        margin,
        sum(bank(leg) for leg in grounded),
        sum(pitch(leg, legs) for leg in grounded),
        balanced,
    )


# ---------------------------------------------------------------- the walk


def toward(position: int, target: int, reach: int) -> int:
    """Section 14: `position` moved at most `reach` towards `target`."""
    if target >= position:
        return min(target, position + reach)
    return max(target, position - reach)


# Section 16: a half body-unit along the body, in u, and how far ahead of its nominal place a foot
# sits at back = 0, in u.
HALF_UNIT_ALONG = {6: Fraction(100, 3), 8: Fraction(175, 6)}
RELAXED_AHEAD = 10


@cache
def carrying(
    heights: tuple[Fraction, ...],
    footprints: tuple[tuple[Fraction, Fraction], ...] | None = None,
) -> frozenset[int]:
    """Section 14 step 2, read literally: every plane through three feet with non-collinear
    footprints and no foot below it; those highest at the origin; the feet on all of them.
    Heights (and section 16's footprints) are brought to a common denominator so the planes are
    integer combinations."""
    legs = len(heights)
    scale = math.lcm(*(h.denominator for h in heights))
    if footprints is None:
        footprints = tuple(
            (Fraction(x), Fraction(y))
            for x, y in (foot(leg, legs) for leg in range(legs))
        )
    flat = math.lcm(*(v.denominator for xy in footprints for v in xy))
    points = [
        (
            int(footprints[leg][0] * flat),
            int(footprints[leg][1] * flat),
            int(heights[leg] * scale),
        )
        for leg in range(legs)
    ]
    # The best plane's height at the origin as the fraction best_num / best_den (best_den > 0).
    best: tuple[int, int] | None = None
    common: frozenset[int] = frozenset(range(legs))
    for i in range(legs):
        for j in range(i + 1, legs):
            for k in range(j + 1, legs):
                (x1, y1, z1), (x2, y2, z2), (x3, y3, z3) = (
                    points[i],
                    points[j],
                    points[k],
                )
                det = (x2 - x1) * (y3 - y1) - (x3 - x1) * (y2 - y1)
                if det == 0:
                    continue
                # det x z = p x + q y + c through the three feet (Cramer's rule).
                p = (z2 - z1) * (y3 - y1) - (z3 - z1) * (y2 - y1)
                q = (x2 - x1) * (z3 - z1) - (x3 - x1) * (z2 - z1)
                c = z1 * det - p * x1 - q * y1
                sign = 1 if det > 0 else -1
                on_plane = 0
                for leg, (x, y, z) in enumerate(points):
                    gap = sign * (z * det - p * x - q * y - c)
                    if gap < 0:
                        break
                    if gap == 0:
                        on_plane |= 1 << leg
                else:
                    on = frozenset(leg for leg in range(legs) if on_plane >> leg & 1)
                    height = (sign * c, abs(det))
                    if best is None or height[0] * best[1] > best[0] * height[1]:
                        best, common = height, on
                    elif height[0] * best[1] == best[0] * height[1]:
                        common = common & on
    return common


def tenth_heights(
    caps: tuple[Leg, ...], up: tuple[int, ...], new_up: tuple[int, ...], k: int
) -> tuple[Fraction, ...]:
    """Section 14 step 1: every foot's height (quanta) at the middle of tenth `k`."""
    heights = []
    for leg, c in enumerate(caps):
        if c.lift_time == 0:
            heights.append(Fraction(new_up[leg]))
            continue
        den = 20 * min(1000, c.lift_time)
        reach = c.vertical_rate * 1000 * (2 * k + 1)
        heights.append(Fraction(toward(up[leg] * den, new_up[leg] * den, reach), den))
    return tuple(heights)


@cache
def tenth_carrying(
    caps: tuple[Leg, ...], up: tuple[int, ...], new_up: tuple[int, ...]
) -> tuple[frozenset[int], ...]:
    """Section 14 steps 1 and 2: the carrying feet of each tenth of a move."""
    return tuple(carrying(tenth_heights(caps, up, new_up, k)) for k in range(10))


def moving_footprints(
    caps: tuple[Leg, ...], back: tuple[int, ...], new_back: tuple[int, ...], k: int
) -> tuple[tuple[Fraction, Fraction], ...]:
    """Section 16 step 1: every footprint (half body-units) at the middle of tenth `k`: the
    foot's back position there, in u, moves it from RELAXED_AHEAD ahead of its nominal place."""
    legs = len(caps)
    out = []
    for leg, c in enumerate(caps):
        twentieths = toward(
            20 * back[leg], 20 * new_back[leg], c.horizontal_rate * (2 * k + 1)
        )
        back_u = Fraction(twentieths, 20 * 1000)
        x, y = foot(leg, legs)
        out.append((Fraction(x), y + (RELAXED_AHEAD - back_u) / HALF_UNIT_ALONG[legs]))
    return tuple(out)


def solve(rows: list[list[Fraction]], rhs: list[Fraction]) -> list[Fraction] | None:
    """A solution of a linear system by elimination, free unknowns 0; None if none."""
    width = len(rows[0])
    table = [[*row, value] for row, value in zip(rows, rhs)]
    rank = 0
    for col in range(width):
        pivot = next((i for i in range(rank, len(table)) if table[i][col]), None)
        if pivot is None:
            continue
        table[rank], table[pivot] = table[pivot], table[rank]
        lead = table[rank][col]
        table[rank] = [v / lead for v in table[rank]]
        for i in range(len(table)):
            if i != rank and table[i][col]:
                f = table[i][col]
                table[i] = [a - f * b for a, b in zip(table[i], table[rank])]
        rank += 1
    if any(not any(row[:-1]) and row[-1] for row in table):
        return None
    out = [Fraction(0)] * width
    for row in table[:rank]:
        out[next(c for c in range(width) if row[c])] = row[-1]
    return out


@cache
def elastic_shares(
    feet: frozenset[int],
    legs: int,
    footprints: tuple[tuple[Fraction, Fraction], ...] | None = None,
) -> dict[int, Fraction] | None:
    """Section 15: the non-negative shares of `feet` with sum 1 and no moment about the origin
    whose sum of squares is least; over every subset, the least-norm solution on it. At the
    nominal footprints, or (section 16) at `footprints`."""
    best = None
    members = sorted(feet)

    def at(j: int) -> tuple[Fraction, Fraction]:
        if footprints is not None:
            return footprints[j]
        return Fraction(foot(j, legs)[0]), Fraction(foot(j, legs)[1])

    for size in range(1, len(members) + 1):
        for subset in itertools.combinations(members, size):
            cols = [(Fraction(1), *at(j)) for j in subset]
            gram = [
                [sum(c[r] * c[s] for c in cols) for s in range(3)] for r in range(3)
            ]
            m = solve(gram, [Fraction(1), Fraction(0), Fraction(0)])
            if m is None:
                continue
            w = [sum(c[r] * m[r] for r in range(3)) for c in cols]
            sums = [sum(c[r] * x for c, x in zip(cols, w)) for r in range(3)]
            if sums != [1, 0, 0] or min(w) < 0:
                continue
            energy = sum(x * x for x in w)
            if best is None or energy < best[0]:
                best = (energy, dict(zip(subset, w)))
    return None if best is None else best[1]


# A pure function of its arguments, so it is memoised: a cyclic gait repeats its moves, and the
# literal reading of sections 15 and 16 (a hull and a least-squares solve per tenth) is slow.
@cache
def transit_move(
    caps: tuple[Leg, ...],
    up: tuple[int, ...],
    new_up: tuple[int, ...],
    back: tuple[int, ...],
    new_back: tuple[int, ...],
    turning_permille: int,
    model: str = "v3",
) -> tuple[int, Fraction, tuple[int, ...]]:
    """Section 14 (section 15 for `v4`, 16 for `v5`, 17 for `v6`): one move in tenths. Returns
    its ticks, its turning push (quanta; for `v6` its tenths' pushes each rounded to whole ticks)
    and the carrying leg mask of each tenth."""
    ticks = 0
    # The push difference in 1/8400 quanta (tenths of a quantum, side means times 840).
    turn_8400 = 0
    # Section 17: the sum of the tenths' load-weighted pushes, each rounded to whole ticks.
    turn_ticks = 0
    masks = []
    if model in MOVING_MODELS:
        footprints = [moving_footprints(caps, back, new_back, k) for k in range(10)]
        tenths = [
            carrying(tenth_heights(caps, up, new_up, k), footprints[k])
            for k in range(10)
        ]
    else:
        tenths = list(tenth_carrying(caps, up, new_up))
    for k, on in enumerate(tenths):
        masks.append(sum(1 << leg for leg in on))
        if not on:
            continue
        travel = {}
        for leg in on:
            c = caps[leg]
            start = toward(10 * back[leg], 10 * new_back[leg], c.horizontal_rate * k)
            end = toward(
                10 * back[leg], 10 * new_back[leg], c.horizontal_rate * (k + 1)
            )
            travel[leg] = end - start
        right = [t for leg, t in travel.items() if leg % 2 == 0]
        left = [t for leg, t in travel.items() if leg % 2 == 1]
        # Ticks per tenth of a quantum: 840000 / 10.
        if model in ("v4", *MOVING_MODELS):
            where = footprints[k] if model in MOVING_MODELS else None
            shares = elastic_shares(frozenset(on), len(caps), where)
            assert shares is not None, (
                f"carrying set {sorted(on)} cannot hold the centre"
            )
            weighed = sum(shares.get(leg, 0) * t for leg, t in travel.items())
            forward = round_half_away(84000 * weighed)
        else:
            forward = exact_div(84000 * sum(travel.values()), len(travel))
        side_unit = 84 * turning_permille
        m_right = exact_div(side_unit * sum(right), len(right)) if right else 0
        m_left = exact_div(side_unit * sum(left), len(left)) if left else 0
        ticks += forward - abs(m_right - m_left)
        if model in MOVING_MODELS:
            # Section 16: the load-weighted yaw push, 2 x sum of side x share x travel, in tenths
            # of a quantum (an exact fraction).
            push = 2 * sum(
                shares.get(leg, 0) * t * bank(leg) for leg, t in travel.items()
            )
            turn_8400 += 840 * push
            # Section 17: rounded once per tenth, 84000 ticks per tenth of a quantum.
            turn_ticks += round_half_away(84000 * push)
            continue
        if right:
            turn_8400 += sum(right) * (840 // len(right))
        if left:
            turn_8400 -= sum(left) * (840 // len(left))
    if model == "v6":
        return ticks, Fraction(turn_ticks, TICKS_PER_QUANTUM), tuple(masks)
    return ticks, Fraction(turn_8400, 8400), tuple(masks)


def exact_div(numerator: int, denominator: int) -> int:
    quotient, remainder = divmod(numerator, denominator)
    if remainder:
        raise AssertionError(
            f"{numerator} / {denominator} is not a whole number of ticks"
        )
    return quotient


# Section 17: the track width (700/3 u) in ticks, and the factor's scale Q.
TRACK_WIDTH_TICKS = 196000000000
FACTOR_ONE = 2**40


def straightening_factor(turn_ticks: int) -> int:
    """Section 17: Q x the Pade approximant (60 W^2 - 7 T^2) / (60 W^2 + 3 T^2) of
    sin(theta) / theta, theta = T / W, rounded half up; 0 from its root on."""
    w2 = TRACK_WIDTH_TICKS * TRACK_WIDTH_TICKS
    t2 = turn_ticks * turn_ticks
    if abs(turn_ticks) >= 3 * TRACK_WIDTH_TICKS or 7 * t2 >= 60 * w2:
        return 0
    d = 60 * w2 + 3 * t2
    return (2 * FACTOR_ONE * (60 * w2 - 7 * t2) + d) // (2 * d)


def straightened_total(score_ticks: int, turn_ticks: int) -> int:
    """Section 17: the evaluation's total, its moves' scores S times F / Q, rounded half away
    from zero."""
    return round_half_away(
        Fraction(score_ticks * straightening_factor(turn_ticks), FACTOR_ONE)
    )


def missing_extremes(stance: int, legs: int) -> int:
    """Extreme legs (0, 1, legs - 2, legs - 1) off the ground: the `spread` reading's count."""
    return sum(1 for leg in (0, 1, legs - 2, legs - 1) if not stance >> leg & 1)


def part_ticks(
    stance: int,
    legs: int,
    d_right: int,
    d_left: int,
    model: str,
    turning_permille: int,
) -> tuple[int, Fraction]:
    """One part of a move (section 13): the body moves with the mean of its grounded feet, at half
    that on an unstable stance (version 2; the paper's model: 0). Returns the ticks of forward
    movement minus the turning deduction, and the turning push in quanta."""
    grounded = [leg for leg in range(legs) if stance >> leg & 1]
    right = [leg for leg in grounded if leg % 2 == 0]
    left = [leg for leg in grounded if leg % 2 == 1]
    facts = stance_facts(stance, legs)
    if facts.stable:
        share = 1
    elif model == "v2" and grounded:
        share = 2
    else:
        return 0, Fraction(0)
    forward = exact_div(TICKS_PER_QUANTUM * (d_right + d_left), share * len(grounded))
    # Ticks per quantum of mean push difference, times the weight per mille.
    unit = TICKS_PER_QUANTUM * turning_permille // 1000
    right_mean = exact_div(unit * d_right, share * len(right)) if right else 0
    left_mean = exact_div(unit * d_left, share * len(left)) if left else 0
    turn = Fraction(0)
    if right:
        turn += Fraction(d_right, share * len(right))
    if left:
        turn -= Fraction(d_left, share * len(left))
    return forward - abs(right_mean - left_mean), turn


def turn_u(turn_quanta: Fraction, model: str) -> float:
    """A turning push in u. Version 6's is whole ticks over 840000000, one correctly rounded
    division (section 17); the others' the push in quanta as a double, over 1000."""
    if model == "v6":
        return float(turn_quanta / QUANTA_PER_UNIT)
    return float(turn_quanta) / QUANTA_PER_UNIT


def evaluate(
    gait: Gait,
    caps: list[Leg],
    moves: int = 100,
    trace: bool = False,
    stability: str = "standard",
    model: str = "v2",
) -> dict:
    legs = gait.legs
    up = [c.max_down for c in caps]
    back = [0 for _ in caps]
    total_ticks = 0
    turn_total = Fraction(0)
    records = []
    if model == "paper":
        # Bank 500, pitch 250, missing pair 500 (eight legs) / 0 (six): in u x 1/1000 (quanta).
        bank_quanta, pitch_quanta = 500, 250
        missing_pair_quanta = 500 if legs == 8 else 0
        turning_permille = 500
    else:
        # Sections 13 and 14: versions 2 and 3 deduct nothing for a stable stance's balance;
        # version 3 deducts nothing for turning either.
        bank_quanta = pitch_quanta = missing_pair_quanta = 0
        turning_permille = 0 if model in TRANSIT_MODELS else 62
    # The `spread` stability reading: 250 quanta per extreme leg off the ground, eight legs only.
    missing_extreme_quanta = 250 if stability == "spread" and legs == 8 else 0
    for index in range(moves):
        if index < len(gait.start):
            word = gait.start[index]
        else:
            word = gait.iterative[(index - len(gait.start)) % len(gait.iterative)]
        before = sum(1 << leg for leg in range(legs) if up[leg] <= 0)
        # Step 1 (inhibition) does not apply: Figure 4 text carries no inhibitor mask.
        up_before, back_before = list(up), list(back)
        for leg, c in enumerate(caps):
            if word >> (2 * leg) & 1:
                up[leg] = min(up[leg] + c.vertical_rate, c.max_up)
            else:
                up[leg] = max(up[leg] - c.vertical_rate, c.max_down)
        stance = sum(1 << leg for leg in range(legs) if up[leg] <= 0)
        late = [0] * legs
        early = [0] * legs
        for leg, c in enumerate(caps):
            if word >> (2 * leg + 1) & 1:
                new = min(back[leg] + c.horizontal_rate, c.max_back)
            else:
                new = max(back[leg] - c.horizontal_rate, 0)
            d = new - back[leg]
            back[leg] = new
            if model != "v2":
                # The paper's model; versions 3 and 4 score the move from its tenths below.
                late[leg] = d if stance >> leg & 1 else 0
                continue
            # Section 13: the foot travels at its rate from the start of the move; the handover
            # is half the lift time in (at most the whole move).
            handover = min((c.lift_time + 1) // 2, 1000)
            reach = round_half_away(Fraction(c.horizontal_rate * handover, 1000))
            first = (1 if d > 0 else -1) * min(abs(d), reach) if d else 0
            early[leg] = first if before >> leg & 1 else 0
            late[leg] = d - first if stance >> leg & 1 else 0
        facts = stance_facts(stance, legs)
        carrying_masks = None
        if model in TRANSIT_MODELS:
            # Sections 14 to 17: the move in tenths, from the positions before and after it.
            ticks, move_turn, carrying_masks = transit_move(
                tuple(caps),
                tuple(up_before),
                tuple(up),
                tuple(back_before),
                tuple(back),
                turning_permille,
                model,
            )
            balance = 0
        else:

            def side_sums(values: list[int]) -> tuple[int, int]:
                return sum(values[0::2]), sum(values[1::2])

            late_ticks, late_turn = part_ticks(
                stance, legs, *side_sums(late), model, turning_permille
            )
            early_ticks, early_turn = part_ticks(
                before, legs, *side_sums(early), model, turning_permille
            )
            balance = 0
            if facts.stable:
                balance = TICKS_PER_QUANTUM * (
                    bank_quanta * abs(facts.bank_sum)
                    + pitch_quanta * abs(facts.pitch_sum)
                    + (0 if facts.balanced_pair else missing_pair_quanta)
                    + missing_extreme_quanta * missing_extremes(stance, legs)
                )
            ticks = late_ticks + early_ticks - balance
            move_turn = late_turn + early_turn
        total_ticks += ticks
        turn_total += move_turn
        if trace:
            q = QUANTA_PER_UNIT
            record = {
                "index": index,
                "applied": word,
                "stance": stance,
                "stable": facts.stable,
                "margin": facts.margin,
                "up": [u / q for u in up],
                "back": [b / q for b in back],
                "balance_deduction": balance / (q * TICKS_PER_QUANTUM),
                "turn": turn_u(move_turn, model),
                "score": ticks / (q * TICKS_PER_QUANTUM),
            }
            if carrying_masks is not None:
                record["carrying"] = list(carrying_masks)
            records.append(record)
    if model == "v6":
        # Section 17: the moves' scores (version 5's) times the factor of the whole turn.
        turn_ticks = turn_total * TICKS_PER_QUANTUM
        assert turn_ticks.denominator == 1, (
            f"{turn_ticks} is not a whole number of ticks"
        )
        total_ticks = straightened_total(total_ticks, int(turn_ticks))
    denominator = moves * TICKS_PER_QUANTUM * QUANTA_PER_UNIT
    # Python's int / int is the correctly rounded quotient, as is one IEEE-754 division of
    # two integers that are exact doubles.
    fitness = total_ticks / denominator
    return {
        "fitness": fitness,
        "fitness_6": f"{fitness:.6f}",
        "ticks": total_ticks,
        "turn": turn_u(turn_total, model),
        "legs": legs,
        "moves": moves,
        "model": model,
        "trace": records if trace else None,
    }


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gaits", nargs="+", metavar="GAIT_FILE")
    parser.add_argument("--capabilities", metavar="FILE")
    parser.add_argument("--moves", type=int, default=100)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--trace", action="store_true")
    parser.add_argument(
        "--stability", choices=["standard", "spread"], default="standard"
    )
    parser.add_argument(
        "--model", choices=["v2", "v3", "v4", "v5", "v6", "paper"], default="v2"
    )
    args = parser.parse_args(argv)
    if args.moves < 1:
        parser.error(f"--moves is {args.moves}, expected at least 1")
    caps_text = None
    if args.capabilities:
        with open(args.capabilities, encoding="utf-8") as f:
            caps_text = f.read()
    status = 0
    caps_by_legs: dict[int, list[Leg]] = {}
    for path in args.gaits:
        try:
            with open(path, encoding="utf-8") as f:
                gait = parse_gait(f.read())
            if gait.legs not in caps_by_legs:
                caps_by_legs[gait.legs] = (
                    parse_capabilities(caps_text, gait.legs)
                    if caps_text is not None
                    else default_capabilities(gait.legs)
                )
            caps = caps_by_legs[gait.legs]
            result = evaluate(
                gait, caps, args.moves, args.trace, args.stability, args.model
            )
        except (ModelError, tomllib.TOMLDecodeError, OSError) as error:
            print(f"model.py: {path}: {error}", file=sys.stderr)
            status = 1
            continue
        result["gait"] = path
        if args.json:
            print(json.dumps(result))
        elif len(args.gaits) == 1:
            print(f"fitness {result['fitness_6']}")
        else:
            print(f"{path}\tfitness {result['fitness_6']}")
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
