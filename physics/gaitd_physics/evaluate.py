"""Playing gaits on the physics robot from rest, faster than real time, and what they did."""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass

from .damage import LegDamage
from .gait import Gait
from .robot import Robot

SETTLE_SECONDS = 0.3


@dataclass(frozen=True)
class Outcome:
    """One gait's run: distances in metres along and across the body's initial heading."""

    legs: int
    moves: int
    seconds: float
    distance_m: float
    lateral_m: float
    heading_deg: float
    max_roll_deg: float
    max_pitch_deg: float
    fell: bool
    speed_m_s: float
    body_lengths: float

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


TENTHS = 10


@dataclass(frozen=True)
class Tenth:
    """One tenth of a move as the physics robot lived it: how far the body turned (degrees,
    counter-clockwise positive, as `heading_deg`) and each foot's share of the floor's normal
    force at the tenth's end (0 for a foot in the air; all 0 if no foot touches)."""

    yaw_deg: float
    shares: tuple[float, ...]

    def to_dict(self) -> dict[str, object]:
        return {"yaw_deg": self.yaw_deg, "shares": list(self.shares)}


class Evaluator:
    """One robot (body plan and damage), reused for many gaits: each starts from the same rest."""

    def __init__(self, legs: int, damages: dict[int, LegDamage] | None = None) -> None:
        self.robot = Robot(legs, dict(damages or {}))

    def run(self, gait: Gait, moves: int = 100) -> Outcome:
        return self._play(gait, moves, None)

    def run_in_tenths(self, gait: Gait, moves: int = 100) -> tuple[Outcome, list[list[Tenth]]]:
        """`run`, with every move's tenths: what model versions 3 and later score a move by, so
        a model's carrying feet and turn can be set against physics tenth by tenth. The robot
        steps through the same timesteps as `run`, so the outcome's distance and heading are
        `run`'s."""
        moves_in_tenths: list[list[Tenth]] = []
        outcome = self._play(gait, moves, moves_in_tenths)
        return outcome, moves_in_tenths

    def _play(self, gait: Gait, moves: int, tenths: list[list[Tenth]] | None) -> Outcome:
        if gait.legs != self.robot.legs:
            raise ValueError(f"gait is for {gait.legs} legs, the robot has {self.robot.legs}")
        robot = self.robot
        robot.reset()
        robot.settle(SETTLE_SECONDS)
        steps = robot.params.steps_per_move
        boundaries = [round(steps * k / TENTHS) for k in range(TENTHS + 1)]
        for word in gait.activations(moves):
            if tenths is None:
                robot.move(word)
                continue
            robot.set_activation(word)
            move: list[Tenth] = []
            for start, end in itertools.pairwise(boundaries):
                before = robot.pose().heading_deg
                robot.step(end - start)
                loads = robot.foot_loads()
                total = sum(loads)
                move.append(
                    Tenth(
                        yaw_deg=_wrapped(robot.pose().heading_deg - before),
                        shares=tuple(load / total if total > 0 else 0.0 for load in loads),
                    )
                )
            tenths.append(move)
        pose = robot.pose()
        seconds = moves * robot.params.move_seconds
        return Outcome(
            legs=robot.legs,
            moves=moves,
            seconds=seconds,
            distance_m=pose.forward_m,
            lateral_m=pose.lateral_m,
            heading_deg=pose.heading_deg,
            max_roll_deg=robot.max_roll_deg,
            max_pitch_deg=robot.max_pitch_deg,
            fell=robot.fell,
            speed_m_s=pose.forward_m / seconds if seconds > 0 else 0.0,
            body_lengths=pose.forward_m / robot.params.body_length,
        )


def _wrapped(degrees: float) -> float:
    """An angle difference in (-180, 180]."""
    return degrees - 360.0 * round(degrees / 360.0)
