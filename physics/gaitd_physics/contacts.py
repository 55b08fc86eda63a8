"""Which feet carry the physics robot, move by move, and how much of the ranking gap that explains.

docs/reality.md section 5 ("What the contacts explain"): the physics robot is traced a tenth of a
move at a time (which feet touch the floor), and four walking rules are scored against its
distance on the gaits of section 1:

- *v2*: model version 2 as gaitd computes it (tests/reference_model/model.py);
- *observed contacts*: the body moves with the mean displacement of the feet physics shows on the
  floor in each tenth of a move (the model's kinematics, physics' contacts): how far a model that
  knew the contacts could get;
- *lowest plane*: the contacts predicted by geometry alone. The body rests on the plane below its
  feet that is highest under the centre of mass (lifted feet are `1` above grounded ones): a
  stance that does not hold the centre tips onto lifted feet, and a balanced edge through the
  centre carries the body alone. `inter` takes the feet common to every such plane, `avg` averages
  over the planes;
- *transit plane* (`transit_walk`): the lowest plane again, with each foot where its wires have
  carried it a tenth of a move at a time, so a foot that is lifting or lowering is part way up;
  from the model's state and capabilities alone, no physics in it.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from .calibrate import LegCapabilities, measure_spring, nominal_capabilities
from .evaluate import SETTLE_SECONDS
from .gait import Gait, parse_json
from .robot import Robot
from .stats import spearman

MOVES = 100
SAMPLES_PER_MOVE = 10
# The model's default capabilities (docs/model.md section 3), in u and u per move.
MAX_BACK, HORIZONTAL_RATE = 20, 10
VERTICAL_RATE, MAX_UP = 10, 10
# Half the default lift time of one move: the handover of docs/model.md section 13.
EARLY_REACH = 5
# How far a foot's backward position moves its footprint, in half body-units per u: small enough
# that only ties move (an edge through the centre), none of the rest.
SHIFT = Fraction(1, 10**30)
# Model version 5's body (docs/model.md section 16): u per half body-unit along the body (half the
# distance between two leg pairs: 10 mm and 8.75 mm at 0.3 mm per u), and how far ahead of its
# nominal position a foot sits when it is all the way forward (`back = 0`: half the nominal 20 u
# stroke, so the stroke is centred on the segment).
HALF_UNIT_ALONG_U = {6: Fraction(100, 3), 8: Fraction(175, 6)}
RELAXED_AHEAD_U = Fraction(10)


def foot(leg: int, legs: int) -> tuple[int, int]:
    """Nominal foot position in half body-units, as docs/model.md section 1."""
    segments = legs // 2
    return (2 if leg % 2 == 0 else -2, (segments - 1) - 2 * (leg // 2))


Trace = list[tuple[int, list[frozenset[int]]]]


def trace(robot: Robot, gait: Gait) -> tuple[Trace, float]:
    """Per move: the activation and the feet on the floor at the end of each tenth of it; and the
    forward distance (m) along the initial heading after the walk."""
    robot.reset()
    robot.settle(SETTLE_SECONDS)
    steps = robot.params.steps_per_move // SAMPLES_PER_MOVE
    moves: Trace = []
    for word in gait.activations(MOVES):
        robot.set_activation(word)
        samples = []
        for _ in range(SAMPLES_PER_MOVE):
            robot.step(steps)
            samples.append(frozenset(robot.feet_down()))
        moves.append((word, samples))
    return moves, robot.pose().forward_m


def displacements(word: int, back: list[int], legs: int) -> list[int]:
    """Each foot's backward travel this move (u), updating `back`."""
    out = []
    for leg in range(legs):
        if word >> (2 * leg + 1) & 1:
            new = min(back[leg] + HORIZONTAL_RATE, MAX_BACK)
        else:
            new = max(back[leg] - HORIZONTAL_RATE, 0)
        out.append(new - back[leg])
        back[leg] = new
    return out


def grounded(up: list[int]) -> int:
    """The stance: bit `leg` set when the leg's foot is down."""
    return sum(1 << leg for leg, height in enumerate(up) if height <= 0)


def vertical_step(word: int, up: list[int]) -> int:
    """Moves each foot up or down by its rate (the default capabilities), updating `up`, and
    returns the stance after the move."""
    for leg in range(len(up)):
        if word >> (2 * leg) & 1:
            up[leg] = min(up[leg] + VERTICAL_RATE, MAX_UP)
        else:
            up[leg] = max(up[leg] - VERTICAL_RATE, 0)
    return grounded(up)


def mean(values: Sequence[float]) -> float:
    return sum(values) / len(values) if values else 0.0


def observed_walk(moves: Trace, legs: int) -> float:
    """Mean u per move if the body moved with the mean of the feet physics shows down."""
    back = [0] * legs
    total = 0.0
    for word, samples in moves:
        travel = displacements(word, back, legs)
        for sample, down in enumerate(samples):
            start, end = sample / SAMPLES_PER_MOVE, (sample + 1) / SAMPLES_PER_MOVE
            step = []
            for leg in down:
                duration = abs(travel[leg]) / HORIZONTAL_RATE
                share = max(0.0, min(end, duration) - start) / duration if duration else 0.0
                step.append(travel[leg] * share)
            total += mean(step)
    return total / len(moves)


def moving_footprints(backs: Sequence[Fraction]) -> tuple[tuple[Fraction, Fraction], ...]:
    """Model version 5's footprints (docs/model.md section 16), in half body-units: each foot
    where its backward position `backs[leg]` (u) has carried it along the body, from
    `RELAXED_AHEAD_U` ahead of its nominal position at `back = 0`."""
    legs = len(backs)
    along = HALF_UNIT_ALONG_U[legs]
    return tuple(
        (Fraction(x), y + (RELAXED_AHEAD_U - backs[leg]) / along)
        for leg, (x, y) in ((leg, foot(leg, legs)) for leg in range(legs))
    )


@cache
def supporting_planes(
    heights: tuple[Fraction, ...],
    backs: tuple[Fraction, ...] | None = None,
    footprints: tuple[tuple[Fraction, Fraction], ...] | None = None,
    compliance: Fraction = Fraction(0),
) -> tuple[frozenset[int], ...]:
    """The feet on each highest supporting plane, for feet at these heights (u above the plane of
    the grounded feet; any unit, only their ratios matter): the planes `z = p x + q y + r` through
    three feet (or the level plane of height 0) with every foot on or above them, highest at the
    centre of mass `(0, 0)`. Where the body rests when it is rigid and nothing else touches the
    floor; several planes when the centre lies on an edge they share. Exact (rational arithmetic),
    so ties are ties. The feet stand at their nominal footprints, or at `footprints`. With a
    `compliance` (same unit as the heights) a foot within it above a plane is on it too: the
    contacts give that much before a foot lets go (the `compliant` reading)."""
    legs = len(heights)
    if footprints is None:
        footprints = tuple(
            (Fraction(x), Fraction(y)) for x, y in map(foot, range(legs), [legs] * legs)
        )
    points = [(*footprints[leg], heights[leg]) for leg in range(legs)]
    if backs is not None:
        points = [(x, y - SHIFT * backs[leg], z) for leg, (x, y, z) in enumerate(points)]
    planes: list[tuple[Fraction, Fraction, Fraction]] = [(Fraction(0), Fraction(0), Fraction(0))]
    for a, b, c in itertools.combinations(points, 3):
        # Solve z = p x + q y + r through three points (Cramer's rule, exact).
        det = a[0] * (b[1] - c[1]) - a[1] * (b[0] - c[0]) + (b[0] * c[1] - b[1] * c[0])
        if det == 0:
            continue
        p = Fraction(a[2] * (b[1] - c[1]) - a[1] * (b[2] - c[2]) + (b[2] * c[1] - b[1] * c[2]), det)
        q = Fraction(a[0] * (b[2] - c[2]) - a[2] * (b[0] - c[0]) + (b[0] * c[2] - b[2] * c[0]), det)
        r = Fraction(
            a[0] * (b[1] * c[2] - b[2] * c[1])
            - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]),
            det,
        )
        planes.append((p, q, r))
    below = [(r, p, q) for p, q, r in planes if all(p * x + q * y + r <= z for x, y, z in points)]
    height = max(r for r, _, _ in below)
    tight = {
        frozenset(i for i, (x, y, z) in enumerate(points) if z - (p * x + q * y + r) <= compliance)
        for r, p, q in below
        if r == height
    }
    return tuple(sorted(tight, key=sorted))


def plane_contacts(stance: int, legs: int, rule: str) -> tuple[frozenset[int], ...]:
    """The contact sets of the lowest-plane rule for a stance (grounded legs' bits): lifted feet
    `1` above grounded ones."""
    heights = tuple(Fraction(0 if stance >> leg & 1 else 1) for leg in range(legs))
    tight = supporting_planes(heights)
    if rule == "inter":
        return (frozenset.intersection(*tight),)
    return tight


def plane_walk(gait: Gait, rule: str) -> float:
    """Mean u per move under the lowest-plane contacts, with version 2's handover."""
    legs = gait.legs
    up = [0] * legs
    back = [0] * legs
    total = 0.0
    for word in gait.activations(MOVES):
        before = grounded(up)
        after = vertical_step(word, up)
        travel = displacements(word, back, legs)
        early = [math.copysign(min(abs(d), EARLY_REACH), d) if d else 0.0 for d in travel]
        late = [d - e for d, e in zip(travel, early, strict=True)]
        for stance, part in ((before, early), (after, late)):
            sets = plane_contacts(stance, legs, rule)
            total += mean([mean([part[leg] for leg in s]) for s in sets])
    return total / MOVES


def quanta(value: float) -> Fraction:
    """A capability as gaitd's model holds it: whole thousandths of a unit, rounded half away
    from zero (docs/model.md section 3)."""
    whole = math.floor(abs(value) * 1000 + 0.5)
    return Fraction(whole if value >= 0 else -whole, 1000)


def _toward(position: Fraction, target: Fraction, reach: Fraction) -> Fraction:
    """`position` moved at most `reach` towards `target`."""
    if target >= position:
        return min(target, position + reach)
    return max(target, position - reach)


@dataclass(frozen=True)
class Axes:
    """One leg's capabilities in u, exact (as gaitd's model holds them)."""

    max_up: Fraction
    max_down: Fraction
    max_back: Fraction
    vertical_rate: Fraction
    horizontal_rate: Fraction
    lift_time: Fraction


# The readings of a part where several planes are highest (the centre on an edge they share),
# docs/reality.md "Model version 3 in gaitd": `inter` (gaitd's version 3) is carried by the feet
# common to those planes; `avg` is the mean over the planes, each carried by its own feet;
# `union` by every foot on any of them; `most` by the feet common to the planes with the most
# feet on them (a level stance before a tilt onto a foot in transit); `shift` moves each footprint
# back by an infinitesimal multiple of its foot's position (`SHIFT`), which tips the body off most
# edges, then takes the feet common to the planes that remain highest; `elastic` is `inter`'s
# feet, the body moving with their travel weighted by `elastic_loads` instead of its plain mean;
# `moving` is `elastic` with every foot where its stroke has carried it (`moving_footprints`), for
# the planes and for the loads alike (model version 5); `compliant` is `moving` with every foot
# within `COMPLIANCE_U` above the highest plane carrying too (docs/reality.md, "Model version 6
# in gaitd": the physics robot's contacts give about that much before a foot lets go); `sprung`
# is `moving`'s feet and footprints with the loads of a rigid body on equal linear springs
# (`spring_loads`), every foot carrying as far as the sunk ground reaches it, with the springs'
# compliance measured on the bench (`calibrate.measure_spring`).
READINGS = ("inter", "avg", "union", "most", "shift", "elastic", "moving", "compliant", "sprung")
# 1 u = 0.3 mm: a foot whose lift takes a whole move has risen half of it at the middle of a
# move's first tenth, and a third of the weight is still on such feet at the tenth's end
# (judge --part tenths); a foot whose lift takes half a move has risen 1 u there, a quarter-move
# one 2 u, and those carry under a tenth of it.
COMPLIANCE_U = Fraction(1)
# The readings whose feet stand where their strokes have carried them (model version 5's body).
MOVING_READINGS = ("moving", "compliant", "sprung")
# The readings that need a measured spring compliance (`spring_u`, u) to score a walk.
SPRUNG_READINGS = ("sprung",)


def _row_reduce(rows: list[list[Fraction]], columns: int) -> tuple[list[list[Fraction]], list[int]]:
    """`rows` in reduced row echelon form over their first `columns` columns (Gauss-Jordan,
    exact), and the pivot column of each leading row."""
    reduced = [list(row) for row in rows]
    pivots: list[int] = []
    for column in range(columns):
        r = len(pivots)
        pivot = next((i for i in range(r, len(reduced)) if reduced[i][column] != 0), None)
        if pivot is None:
            continue
        reduced[r], reduced[pivot] = reduced[pivot], reduced[r]
        reduced[r] = [v / reduced[r][column] for v in reduced[r]]
        for i, row in enumerate(reduced):
            if i != r and row[column] != 0:
                factor = row[column]
                reduced[i] = [a - factor * b for a, b in zip(row, reduced[r], strict=True)]
        pivots.append(column)
    return reduced, pivots


def _solve(matrix: list[list[Fraction]], rhs: list[Fraction]) -> list[Fraction] | None:
    """One solution of a linear system (free variables 0), exact; None if it has none."""
    n = len(matrix[0])
    rows, pivots = _row_reduce([[*row, value] for row, value in zip(matrix, rhs, strict=True)], n)
    if any(all(v == 0 for v in row[:-1]) and row[-1] != 0 for row in rows):
        return None
    solution = [Fraction(0)] * n
    for i, column in enumerate(pivots):
        solution[column] = rows[i][-1]
    return solution


@cache
def elastic_loads(
    feet: frozenset[int],
    legs: int,
    footprints: tuple[tuple[Fraction, Fraction], ...] | None = None,
) -> dict[int, Fraction] | None:
    """The share of the body's weight on each of `feet` when they alone carry it and every foot
    is an equal spring: the non-negative shares that hold the centre of gravity (sum 1, no moment
    about the origin) with the least sum of squares, the elastic solution. Exact; None when no
    shares hold it (the centre outside the feet's footprint). The feet stand at their nominal
    footprints, or at `footprints`."""
    best: tuple[Fraction, dict[int, Fraction]] | None = None
    for size in range(1, len(feet) + 1):
        for subset in itertools.combinations(sorted(feet), size):
            points = [footprints[leg] if footprints else foot(leg, legs) for leg in subset]
            rows = [
                [Fraction(1)] * size,
                [Fraction(x) for x, _ in points],
                [Fraction(y) for _, y in points],
            ]
            # The least-norm solution lies in the row space: shares = rows^T m, rows rows^T m = b.
            gram = [[sum(a * b for a, b in zip(r, s, strict=True)) for s in rows] for r in rows]
            multipliers = _solve(gram, [Fraction(1), Fraction(0), Fraction(0)])
            if multipliers is None:
                continue
            shares = [sum(rows[i][j] * multipliers[i] for i in range(3)) for j in range(size)]
            held = all(
                sum(rows[i][j] * shares[j] for j in range(size)) == (1 if i == 0 else 0)
                for i in range(3)
            )
            if not held or min(shares) < 0:
                continue
            energy = sum(share * share for share in shares)
            if best is None or energy < best[0]:
                best = (energy, dict(zip(subset, shares, strict=True)))
    return best[1] if best else None


# Float tolerance of the guess that orders the exact checks of `spring_forces` (u): the guess only
# decides which contact set is checked first, never the answer.
_GUESS_TOLERANCE = 1e-9


@cache
def _subset_rows(legs: int) -> np.ndarray:
    """Every non-empty subset of the legs as a row of 0/1 (row `k` is the subset whose bits are
    `k + 1`), for the float guess of `spring_forces`."""
    k = np.arange(1, 1 << legs)
    return ((k[:, None] >> np.arange(legs)) & 1).astype(float)


def _spring_order(
    heights: tuple[Fraction, ...],
    footprints: tuple[tuple[Fraction, Fraction], ...],
    spring_u: Fraction,
) -> list[int]:
    """The contact sets (as bit masks) in the order `spring_forces` checks them exactly: every
    subset's restricted spring solution in floating point, all at once, the feasible ones (no
    negative force, equilibrium held) first, by their energy. The true contact set is the
    feasible one of least energy, so it comes first unless rounding hides it; the exact check
    decides either way, so this order costs time when wrong, never correctness."""
    legs = len(heights)
    masks = _subset_rows(legs)
    rows = np.array([[1.0, float(x), float(y)] for x, y in footprints])
    z = np.array([float(h) for h in heights])
    s = float(spring_u)
    gram = (masks @ (rows[:, :, None] * rows[:, None, :]).reshape(legs, 9)).reshape(-1, 3, 3)
    rhs = masks @ (z[:, None] * rows)
    rhs[:, 0] += s
    plane = np.einsum("kij,kj->ki", np.linalg.pinv(gram), rhs)
    forces = (plane @ rows.T - z) * masks
    held = np.abs(forces @ rows - np.array([s, 0.0, 0.0])).max(axis=1)
    scale = _GUESS_TOLERANCE * max(1.0, s, float(np.abs(z).max()))
    feasible = (forces.min(axis=1) >= -scale) & (held <= scale)
    energy = 0.5 * (forces * forces).sum(axis=1) + forces @ z
    order = np.lexsort((energy, ~feasible))
    return [int(k) + 1 for k in order]


def _null_space(rows: list[list[Fraction]]) -> list[list[Fraction]]:
    """A basis of the vectors `n` with `row · n = 0` for every row, exact (reduced row echelon
    form; one basis vector per free column)."""
    width = len(rows[0])
    reduced, pivots = _row_reduce(rows, width)
    basis = []
    for free in (c for c in range(width) if c not in pivots):
        vector = [Fraction(0)] * width
        vector[free] = Fraction(1)
        for i, column in enumerate(pivots):
            vector[column] = -reduced[i][free]
        basis.append(vector)
    return basis


def _feasible(constraints: list[tuple[list[Fraction], Fraction]]) -> bool:
    """Whether some `t` has `c · t <= h` for every `(c, h)`: Fourier-Motzkin elimination, exact
    (a handful of constraints in at most two unknowns here)."""
    while constraints and constraints[0][0]:
        kept = [(c[:-1], h) for c, h in constraints if c[-1] == 0]
        upper = [(c, h) for c, h in constraints if c[-1] > 0]
        lower = [(c, h) for c, h in constraints if c[-1] < 0]
        for cu, hu in upper:
            for cl, hl in lower:
                a, b = cu[-1], -cl[-1]
                combined = [b * x + a * y for x, y in zip(cu[:-1], cl[:-1], strict=True)]
                kept.append((combined, b * hu + a * hl))
        constraints = kept
    return all(h >= 0 for _, h in constraints)


def _spring_check(
    subset: int,
    heights: tuple[Fraction, ...],
    footprints: tuple[tuple[Fraction, Fraction], ...],
    spring_u: Fraction,
) -> tuple[Fraction, ...] | None:
    """The spring forces if exactly the feet of `subset` (a bit mask) may touch: the ground plane
    `(d, a, b)` with `sum pen_i (1, x_i, y_i) = (s, 0, 0)` over the subset, `pen_i = d + a x_i +
    b y_i - z_i`. Accepted (the forces returned, 0 off the subset) when no force is negative
    and some such plane leaves every other foot at `pen <= 0`; None otherwise. On a subset whose
    footprints are collinear (a diagonal through the centre) the plane may still tip about their
    line; the forces do not depend on it, and the other feet need only one tilt that clears them
    (`_feasible`)."""
    legs = len(heights)
    members = [leg for leg in range(legs) if subset >> leg & 1]
    rows = [[Fraction(1), *footprints[leg]] for leg in range(legs)]
    gram = [
        [sum(rows[leg][i] * rows[leg][j] for leg in members) for j in range(3)] for i in range(3)
    ]
    rhs = [sum(heights[leg] * rows[leg][i] for leg in members) for i in range(3)]
    rhs[0] += spring_u
    plane = _solve(gram, rhs)
    if plane is None:
        return None
    pen = [
        sum(r * p for r, p in zip(rows[leg], plane, strict=True)) - heights[leg]
        for leg in range(legs)
    ]
    if any(pen[leg] < 0 for leg in members):
        return None
    others = [leg for leg in range(legs) if leg not in members]
    tilts = _null_space([rows[leg] for leg in members])
    constraints = [
        ([sum(r * n for r, n in zip(rows[leg], tilt, strict=True)) for tilt in tilts], -pen[leg])
        for leg in others
    ]
    if not _feasible(constraints):
        return None
    return tuple(pen[leg] if subset >> leg & 1 else Fraction(0) for leg in range(legs))


# Stances `spring_forces` found no equilibrium for (the centre outside every support): the
# `sprung` reading falls back to `moving` there; `judge --part sprung` reports how many.
UNHELD: set[tuple[Any, ...]] = set()


@cache
def spring_forces(
    heights: tuple[Fraction, ...],
    footprints: tuple[tuple[Fraction, Fraction], ...],
    spring_u: Fraction,
) -> tuple[Fraction, ...] | None:
    """Each foot's spring force (u of penetration) when the body is rigid and every foot an equal
    linear spring of compliance `spring_u` (the `sprung` reading; docs/reality.md, "An
    experiment: sprung feet"). The ground is the plane `P(x, y) = d + a x + b y` in body
    coordinates (footprints in half body-units, the centre of mass at the origin, heights in u
    as `supporting_planes` takes them) where the forces `max(0, P(x_i, y_i) - z_i)` hold the
    body: they sum to `spring_u` and have no moment about the origin. On `n` level feet each
    sinks `spring_u / n`; a foot that lets go once the rigid plane leaves it now carries while
    the sunk ground still reaches it, its load falling with its height, which is the graded
    transfer `judge --part tenths` measured.

    The forces minimise the strictly convex `1/2 sum f_i^2 + sum z_i f_i` over `f >= 0` with
    that equilibrium, so they are unique wherever the centre of mass lies inside the feet's
    footprint; exact (rational arithmetic): each contact set is solved as a 3x3 linear system
    and accepted when its forces are non-negative and every other foot is clear of the ground,
    the sets tried in the order a floating-point guess gives (`_spring_order`), which only
    saves time. None when no set holds the body (the centre outside every support). As
    `spring_u` shrinks to 0 the loads become `elastic_loads` of the feet on the highest plane
    (for a small enough `spring_u` exactly: on fixed feet the forces grow in proportion)."""
    for subset in _spring_order(heights, footprints, spring_u):
        forces = _spring_check(subset, heights, footprints, spring_u)
        if forces is not None:
            return forces
    UNHELD.add((heights, footprints, spring_u))
    return None


@cache
def spring_loads(
    heights: tuple[Fraction, ...],
    footprints: tuple[tuple[Fraction, Fraction], ...],
    spring_u: Fraction,
) -> dict[int, Fraction] | None:
    """The share of the body's weight on each foot that carries any under `spring_forces`
    (force over `spring_u`; feet with none are left out, as they do not count); None where no
    contact set holds the body."""
    forces = spring_forces(heights, footprints, spring_u)
    if forces is None:
        return None
    return {leg: f / spring_u for leg, f in enumerate(forces) if f > 0}


def _part_feet(
    q: tuple[Axes, ...],
    up: tuple[Fraction, ...],
    new_up: tuple[Fraction, ...],
    back: tuple[Fraction, ...],
    new_back: tuple[Fraction, ...],
    samples: int,
    part: int,
) -> tuple[tuple[Fraction, ...], tuple[Fraction, ...]]:
    """Every foot where its wires have carried it at the middle of part `part` of a move: its
    height (u above the grounded feet's plane) and its backward position (u)."""
    middle = Fraction(2 * part + 1, 2 * samples)
    heights = []
    for leg, c in enumerate(q):
        if c.lift_time == 0:
            heights.append(new_up[leg])
            continue
        speed = c.vertical_rate / min(Fraction(1), c.lift_time)
        heights.append(_toward(up[leg], new_up[leg], speed * middle))
    backs = tuple(
        _toward(back[leg], new_back[leg], q[leg].horizontal_rate * middle) for leg in range(len(q))
    )
    return tuple(heights), backs


def _part_planes(
    q: tuple[Axes, ...],
    up: tuple[Fraction, ...],
    new_up: tuple[Fraction, ...],
    back: tuple[Fraction, ...],
    new_back: tuple[Fraction, ...],
    samples: int,
    part: int,
    rule: str,
) -> tuple[tuple[frozenset[int], ...], tuple[tuple[Fraction, Fraction], ...] | None]:
    """The highest supporting planes of part `part` of a move: every foot where its wires have
    carried it at the part's middle (its height, and for the moving readings its place along the
    body, whose footprints come back too; `sprung` gets `moving`'s planes, its fallback)."""
    heights, backs = _part_feet(q, up, new_up, back, new_back, samples, part)
    if rule not in ("shift", *MOVING_READINGS):
        return supporting_planes(heights), None
    if rule == "shift":
        return supporting_planes(heights, backs), None
    footprints = moving_footprints(backs)
    compliance = COMPLIANCE_U if rule == "compliant" else Fraction(0)
    planes = supporting_planes(heights, footprints=footprints, compliance=compliance)
    return planes, footprints


def carriers(planes: tuple[frozenset[int], ...], rule: str) -> list[frozenset[int]]:
    """The carrying feet of a part under a reading of `READINGS`: one set, or (`avg`) one per
    plane, the part's travel being the mean over them."""
    if rule == "avg":
        return list(planes)
    if rule == "union":
        return [frozenset.union(*planes)]
    if rule == "most":
        most = max(len(p) for p in planes)
        return [frozenset.intersection(*(p for p in planes if len(p) == most))]
    if rule in ("inter", "shift", "elastic", *MOVING_READINGS):
        return [frozenset.intersection(*planes)]
    raise ValueError(f"unknown reading of tied planes {rule!r}; expected one of {READINGS}")


def _part_travel(
    q: tuple[Axes, ...],
    back: tuple[Fraction, ...],
    new_back: tuple[Fraction, ...],
    start: Fraction,
    end: Fraction,
    feet: Iterable[int],
) -> dict[int, Fraction]:
    """Each of `feet`'s backward travel (u) between the fractions `start` and `end` of a move."""
    return {
        leg: _toward(back[leg], new_back[leg], q[leg].horizontal_rate * end)
        - _toward(back[leg], new_back[leg], q[leg].horizontal_rate * start)
        for leg in feet
    }


@cache
def _transit_move(
    q: tuple[Axes, ...],
    up: tuple[Fraction, ...],
    new_up: tuple[Fraction, ...],
    back: tuple[Fraction, ...],
    new_back: tuple[Fraction, ...],
    samples: int,
    rule: str = "inter",
    spring_u: Fraction | None = None,
) -> tuple[Fraction, Fraction]:
    """One move under the transit-plane rule (see `transit_walk`): the body's travel, and its
    turning push (the carrying right feet's mean travel minus the carrying left feet's, summed
    over the parts; a side with no carrying foot counts 0), under a reading of `READINGS`.
    `sprung` needs the measured spring compliance `spring_u` (u); where its springs find no
    equilibrium, a part is read as `moving` reads it."""
    if rule in SPRUNG_READINGS and (spring_u is None or spring_u <= 0):
        raise ValueError(f"the {rule!r} reading needs a positive spring_u, got {spring_u!r}")
    total = Fraction(0)
    turn = Fraction(0)
    for part in range(samples):
        start, end = Fraction(part, samples), Fraction(part + 1, samples)
        reading = rule
        if rule in SPRUNG_READINGS:
            assert spring_u is not None
            heights, backs = _part_feet(q, up, new_up, back, new_back, samples, part)
            shares = spring_loads(heights, moving_footprints(backs), spring_u)
            if shares is not None:
                # Version 5's travel and push, every foot weighted by its spring share.
                travel = _part_travel(q, back, new_back, start, end, shares)
                total += sum(shares[leg] * t for leg, t in travel.items())
                turn += 2 * sum(
                    shares[leg] * t * (1 if leg % 2 == 0 else -1) for leg, t in travel.items()
                )
                continue
            reading = "moving"
        planes, footprints = _part_planes(q, up, new_up, back, new_back, samples, part, reading)
        sets = carriers(planes, reading)
        for feet in sets:
            travel = _part_travel(q, back, new_back, start, end, feet)
            weighted = reading in ("elastic", *MOVING_READINGS) and feet
            loads = elastic_loads(feet, len(q), footprints) if weighted else None
            if loads is not None:
                total += sum(loads.get(leg, 0) * t for leg, t in travel.items()) / len(sets)
            elif travel:
                total += sum(travel.values()) / len(travel) / len(sets)
            if reading in MOVING_READINGS and loads is not None:
                # Version 5's push: the carrying feet's load-weighted yaw push, right minus left.
                turn += 2 * sum(
                    loads.get(leg, 0) * t * (1 if leg % 2 == 0 else -1) for leg, t in travel.items()
                )
                continue
            sides = [[t for leg, t in travel.items() if leg % 2 == side] for side in (0, 1)]
            right, left = (sum(side) / len(side) if side else Fraction(0) for side in sides)
            turn += (right - left) / len(sets)
    return total, turn


@dataclass(frozen=True)
class TransitWalk:
    """A walk under the transit-plane rule: mean travel per move (u) and the summed turning push
    (u; positive = the right side pushes more, which turns the robot left)."""

    forward: float
    turn: float

    def straight_forward(self, moves: int, track_u: float) -> float:
        """The mean travel per move along the initial heading, for a robot whose feet sit
        `track_u` apart across the body: the push difference turns it by `turn / track_u`
        radians over the walk, and a steady turn by `θ` keeps `sin θ / θ` of the distance."""
        if moves == 0:
            return 0.0
        angle = self.turn / track_u
        return self.forward * (math.sin(angle) / angle if angle else 1.0)


def _axes(caps: Sequence[LegCapabilities]) -> tuple[Axes, ...]:
    return tuple(
        Axes(
            quanta(c.max_up),
            quanta(c.max_down),
            quanta(c.max_back),
            quanta(c.vertical_rate),
            quanta(c.horizontal_rate),
            quanta(c.lift_time),
        )
        for c in caps
    )


def _states(
    words: Sequence[int], q: tuple[Axes, ...]
) -> Iterator[tuple[tuple[Fraction, ...], ...]]:
    """Per move, `(up, new_up, back, new_back)` by gaitd's automata (docs/model.md section 3)
    from the relaxed state."""
    up = tuple(c.max_down for c in q)
    back = tuple(Fraction(0) for _ in q)
    for word in words:
        new_up = tuple(
            min(up[leg] + c.vertical_rate, c.max_up)
            if word >> (2 * leg) & 1
            else max(up[leg] - c.vertical_rate, c.max_down)
            for leg, c in enumerate(q)
        )
        new_back = tuple(
            min(back[leg] + c.horizontal_rate, c.max_back)
            if word >> (2 * leg + 1) & 1
            else max(back[leg] - c.horizontal_rate, Fraction(0))
            for leg, c in enumerate(q)
        )
        yield up, new_up, back, new_back
        up, back = new_up, new_back


def transit_moves(
    words: Sequence[int],
    caps: Sequence[LegCapabilities],
    samples: int = SAMPLES_PER_MOVE,
    rule: str = "inter",
    spring_u: Fraction | None = None,
) -> Iterator[tuple[Fraction, Fraction]]:
    """Each move of the walk under the *transit plane* rule (see `transit_trace`): the body's
    travel and the turning push, exact. `spring_u` (u) is the `sprung` reading's measured
    compliance."""
    q = _axes(caps)
    for up, new_up, back, new_back in _states(words, q):
        yield _transit_move(q, up, new_up, back, new_back, samples, rule, spring_u)


def transit_planes(
    words: Sequence[int], caps: Sequence[LegCapabilities], samples: int = SAMPLES_PER_MOVE
) -> Iterator[list[tuple[frozenset[int], ...]]]:
    """Each move's highest supporting planes, part by part (the feet on each), unshifted."""
    q = _axes(caps)
    for up, new_up, back, new_back in _states(words, q):
        yield [
            _part_planes(q, up, new_up, back, new_back, samples, part, "inter")[0]
            for part in range(samples)
        ]


def transit_trace(
    words: Sequence[int],
    caps: Sequence[LegCapabilities],
    samples: int = SAMPLES_PER_MOVE,
    rule: str = "inter",
    spring_u: Fraction | None = None,
) -> TransitWalk:
    """The walk under the *transit plane* rule: each move is cut into `samples` equal parts; in
    each, every foot is where its wires have carried it at the part's middle (a lift or lowering
    travels at `vertical_rate / min(1, lift_time)` u per move until it is done, so a foot in
    transit is part way up), the body rests on the feet common to the highest supporting planes of
    those feet (`supporting_planes`), and it moves with their mean backward travel in that part (a
    foot travels at its `horizontal_rate` until it arrives). `spring_u` (u) is the `sprung`
    reading's measured compliance (`calibrate.measure_spring`)."""
    total = Fraction(0)
    turn = Fraction(0)
    for travel, push in transit_moves(words, caps, samples, rule, spring_u):
        total += travel
        turn += push
    forward = float(total / len(words)) if words else 0.0
    return TransitWalk(forward=forward, turn=float(turn))


def transit_walk(
    words: Sequence[int], caps: Sequence[LegCapabilities], samples: int = SAMPLES_PER_MOVE
) -> float:
    """Mean u per move under the transit-plane rule (`transit_trace`)."""
    return transit_trace(words, caps, samples).forward


def report(repo: Path) -> dict[str, Any]:
    """Section 1's distinct gaits: traced in physics, scored by each rule."""
    from .judge import load_reference_model, section_one_gaits

    reference = load_reference_model(repo)
    result: dict[str, Any] = {}
    for legs in (6, 8):
        robot = Robot(legs)
        caps = reference.default_capabilities(legs)
        defaults = nominal_capabilities(legs)
        rows = []
        hits = {"inter": 0, "stance": 0}
        moves_seen = 0
        for _, gait in section_one_gaits(repo, legs):
            moves, distance = trace(robot, gait)
            up = [0] * legs
            for word, samples in moves:
                after = vertical_step(word, up)
                observed = samples[-1]
                moves_seen += 1
                hits["inter"] += observed == plane_contacts(after, legs, "inter")[0]
                hits["stance"] += observed == frozenset(g for g in range(legs) if after >> g & 1)
            model_gait = reference.Gait(legs, list(gait.start), list(gait.iterative))
            rows.append(
                {
                    "physics_m": distance,
                    "v2": float(reference.evaluate(model_gait, caps, MOVES, model="v2")["fitness"]),
                    "observed": observed_walk(moves, legs),
                    "inter": plane_walk(gait, "inter"),
                    "avg": plane_walk(gait, "avg"),
                    "transit": transit_walk(list(gait.activations(MOVES)), defaults),
                }
            )
        physics = [r["physics_m"] for r in rows]
        result[str(legs)] = {
            "gaits": len(rows),
            "rho": {
                rule: spearman([r[rule] for r in rows], physics)
                for rule in ("v2", "observed", "inter", "avg", "transit")
            },
            "end_of_move_contacts_equal": {k: v / moves_seen for k, v in hits.items()},
            "rows": rows,
        }
    return result


def loaded_trace(robot: Robot, gait: Gait) -> tuple[list[list[list[float]]], float]:
    """Per move, per part (`SAMPLES_PER_MOVE` of them): each foot's normal force (N) at the end
    of the part; and the forward distance (m) along the initial heading after the walk."""
    robot.reset()
    robot.settle(SETTLE_SECONDS)
    steps = robot.params.steps_per_move // SAMPLES_PER_MOVE
    moves = []
    for word in gait.activations(MOVES):
        robot.set_activation(word)
        parts = []
        for _ in range(SAMPLES_PER_MOVE):
            robot.step(steps)
            parts.append(robot.foot_loads())
        moves.append(parts)
    return moves, robot.pose().forward_m


def part_travel(
    words: Sequence[int], caps: Sequence[LegCapabilities]
) -> Iterator[list[list[Fraction]]]:
    """Per move, per part: each foot's backward travel in that part (u), by gaitd's automata."""
    q = _axes(caps)
    for _, _, back, new_back in _states(words, q):
        yield [
            [
                _toward(
                    back[leg],
                    new_back[leg],
                    c.horizontal_rate * Fraction(part + 1, SAMPLES_PER_MOVE),
                )
                - _toward(
                    back[leg], new_back[leg], c.horizontal_rate * Fraction(part, SAMPLES_PER_MOVE)
                )
                for leg, c in enumerate(q)
            ]
            for part in range(SAMPLES_PER_MOVE)
        ]


def tie_loads(repo: Path, log: Any = print) -> dict[str, Any]:
    """Who carries the physics robot where the transit plane's highest planes tie (docs/reality.md,
    "Knife edges: which reading of a tie, and what physics says"). On section 1's distinct gaits
    and the `ties` of `judge --part v3` (docs/reality/judge-v3.json), nominal robot:

    - each reading of `READINGS` scores the gaits (u per move), ranked against physics distance;
    - physics' normal forces, part by part: the share of the load on the feet `inter` says carry
      (the mean over the parts where the body touches the floor), overall and in the parts with a
      tie (several highest planes);
    - the *loads* walk: in each part the body moves with the load-weighted mean travel of the feet
      (gaitd's kinematics, physics' loads), how far a model that knew the loads could get."""
    from .judge import _rho, section_one_gaits

    saved = repo / "docs/reality/judge-v3.json"
    ties = json.loads(saved.read_text())["ties"] if saved.exists() else []
    out: dict[str, Any] = {}
    for legs in (6, 8):
        robot = Robot(legs)
        caps = nominal_capabilities(legs)
        # The `sprung` reading's compliance, measured on this robot's bench.
        spring_u = quanta(measure_spring(legs).spring_u)
        gaits: list[tuple[str, Gait, dict[str, Any]]] = [
            ("section 1", gait, {}) for _, gait in section_one_gaits(repo, legs)
        ]
        for tie in ties:
            if tie["legs"] == legs:
                gaits.append(("tie", parse_json(json.dumps(tie["gait"])), {"seed": tie["seed"]}))
        rows = []
        for source, gait, extra in gaits:
            words = list(gait.activations(MOVES))
            loads, distance = loaded_trace(robot, gait)
            row: dict[str, Any] = {"source": source, **extra}
            row["mm_s"] = distance / (MOVES * 0.1) * 1000
            for rule in READINGS:
                spring = spring_u if rule in SPRUNG_READINGS else None
                moves = transit_moves(words, caps, rule=rule, spring_u=spring)
                row[rule] = float(sum(m for m, _ in moves)) / MOVES
            shares, tied_shares, walked = [], [], Fraction(0)
            for move_loads, move_planes, move_travel in zip(
                loads, transit_planes(words, caps), part_travel(words, caps), strict=True
            ):
                for part_loads, planes, travel in zip(
                    move_loads, move_planes, move_travel, strict=True
                ):
                    total = sum(part_loads)
                    if total <= 0:
                        continue
                    share = sum(part_loads[leg] for leg in frozenset.intersection(*planes)) / total
                    shares.append(share)
                    if len(planes) > 1:
                        tied_shares.append(share)
                    walked += sum(
                        Fraction(part_loads[leg]) * travel[leg] for leg in range(legs)
                    ) / Fraction(total)
            row["inter_load_share"] = mean(shares)
            row["tied_parts"] = len(tied_shares) / len(shares) if shares else 0.0
            row["tied_load_share"] = mean(tied_shares)
            row["loads"] = float(walked) / MOVES
            rows.append(row)
        log(f"{legs} legs: {len(rows)} gaits traced")
        section = [r for r in rows if r["source"] == "section 1"]
        figures: dict[str, Any] = {"gaits": len(section)}
        for rule in (*READINGS, "loads"):
            top = sorted(section, key=lambda r: -r[rule])[: max(5, math.ceil(len(section) / 10))]  # noqa: B023
            figures[rule] = [_rho(section, rule, "mm_s"), _rho(top, rule, "mm_s")]
        figures["inter_load_share"] = mean([r["inter_load_share"] for r in section])
        tied = [r for r in section if r["tied_parts"] > 0]
        figures["tied_load_share"] = mean([r["tied_load_share"] for r in tied])
        figures["tied_gaits"] = len(tied)
        out[str(legs)] = {"figures": figures, "rows": rows}
    return out
