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
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import cache
from pathlib import Path
from typing import Any

from .calibrate import LegCapabilities, nominal_capabilities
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


@cache
def supporting_planes(heights: tuple[Fraction, ...]) -> tuple[frozenset[int], ...]:
    """The feet on each highest supporting plane, for feet at these heights (u above the plane of
    the grounded feet; any unit, only their ratios matter): the planes `z = p x + q y + r` through
    three feet (or the level plane of height 0) with every foot on or above them, highest at the
    centre of mass `(0, 0)`. Where the body rests when it is rigid and nothing else touches the
    floor; several planes when the centre lies on an edge they share. Exact (rational arithmetic),
    so ties are ties."""
    legs = len(heights)
    points = [(*foot(leg, legs), heights[leg]) for leg in range(legs)]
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
        frozenset(i for i, (x, y, z) in enumerate(points) if p * x + q * y + r == z)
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


@cache
def _transit_move(
    q: tuple[Axes, ...],
    up: tuple[Fraction, ...],
    new_up: tuple[Fraction, ...],
    back: tuple[Fraction, ...],
    new_back: tuple[Fraction, ...],
    samples: int,
    rule: str = "inter",
) -> tuple[Fraction, Fraction]:
    """One move under the transit-plane rule (see `transit_walk`): the body's travel, and its
    turning push (the carrying right feet's mean travel minus the carrying left feet's, summed
    over the parts; a side with no carrying foot counts 0). With `rule="avg"` a part where several
    planes are highest (the centre on an edge they share) is the mean over those planes, each
    carried by its own feet, instead of being carried by the feet common to them."""
    total = Fraction(0)
    turn = Fraction(0)
    for part in range(samples):
        start, end = Fraction(part, samples), Fraction(part + 1, samples)
        middle = (start + end) / 2
        heights = []
        for leg, c in enumerate(q):
            if c.lift_time == 0:
                heights.append(new_up[leg])
                continue
            speed = c.vertical_rate / min(Fraction(1), c.lift_time)
            heights.append(_toward(up[leg], new_up[leg], speed * middle))
        planes = supporting_planes(tuple(heights))
        carriers = list(planes) if rule == "avg" else [frozenset.intersection(*planes)]
        for feet in carriers:
            travel = {
                leg: _toward(back[leg], new_back[leg], q[leg].horizontal_rate * end)
                - _toward(back[leg], new_back[leg], q[leg].horizontal_rate * start)
                for leg in feet
            }
            if travel:
                total += sum(travel.values()) / len(travel) / len(carriers)
            sides = [[t for leg, t in travel.items() if leg % 2 == side] for side in (0, 1)]
            right, left = (sum(side) / len(side) if side else Fraction(0) for side in sides)
            turn += (right - left) / len(carriers)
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


def transit_moves(
    words: Sequence[int],
    caps: Sequence[LegCapabilities],
    samples: int = SAMPLES_PER_MOVE,
    rule: str = "inter",
) -> Iterator[tuple[Fraction, Fraction]]:
    """Each move of the walk under the *transit plane* rule (see `transit_trace`): the body's
    travel and the turning push, exact. The legs' positions between moves follow gaitd's
    automata (docs/model.md section 3) from the relaxed state."""
    q = tuple(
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
        yield _transit_move(q, up, new_up, back, new_back, samples, rule)
        up, back = new_up, new_back


def transit_trace(
    words: Sequence[int], caps: Sequence[LegCapabilities], samples: int = SAMPLES_PER_MOVE
) -> TransitWalk:
    """The walk under the *transit plane* rule: each move is cut into `samples` equal parts; in
    each, every foot is where its wires have carried it at the part's middle (a lift or lowering
    travels at `vertical_rate / min(1, lift_time)` u per move until it is done, so a foot in
    transit is part way up), the body rests on the feet common to the highest supporting planes of
    those feet (`supporting_planes`), and it moves with their mean backward travel in that part (a
    foot travels at its `horizontal_rate` until it arrives)."""
    total = Fraction(0)
    turn = Fraction(0)
    for travel, push in transit_moves(words, caps, samples):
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
    from .judge import load_reference_model

    reference = load_reference_model(repo)
    saved = json.loads((repo / "docs/reality/points.json").read_text())
    result: dict[str, Any] = {}
    for legs in (6, 8):
        robot = Robot(legs)
        caps = reference.default_capabilities(legs)
        defaults = nominal_capabilities(legs)
        seen: set[str] = set()
        rows = []
        hits = {"inter": 0, "stance": 0}
        moves_seen = 0
        for point in saved[str(legs)]:
            key = json.dumps(point["gait"], sort_keys=True)
            if key in seen:
                continue
            seen.add(key)
            gait = parse_json(json.dumps(point["gait"]))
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
