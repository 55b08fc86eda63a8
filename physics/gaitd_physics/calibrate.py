"""Calibration as a technician does it: the robot on a stand, each wire fired in turn, each foot's
trajectory recorded, and the leg capabilities written as gaitd's capability file."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .damage import LegDamage
from .params import METRES_PER_UNIT, NOMINAL_CAPABILITIES
from .robot import Robot

FIELDS = ("max_up", "max_down", "max_back", "vertical_rate", "horizontal_rate", "lift_time")
# How long each wire is held contracted, then relaxed, during its test.
HOLD_SECONDS = 1.0
REST_SECONDS = 0.3
# A measured value further than this fraction from nominal flags the leg.
FLAG_FRACTION = 0.10
# Travel below this (model units) counts as no movement: the axis's rate is reported as 0.
NO_TRAVEL_U = 0.5


@dataclass(frozen=True)
class LegCapabilities:
    max_up: float
    max_down: float
    max_back: float
    vertical_rate: float
    horizontal_rate: float
    # Moves a full lift or lowering takes (gaitd model version 2, docs/model.md section 13).
    lift_time: float

    def as_dict(self) -> dict[str, float]:
        return {f: getattr(self, f) for f in FIELDS}

    def deviations(self) -> dict[str, float]:
        """Fractional deviation of each field from nominal (absolute in units for max_down)."""
        out = {}
        for f in FIELDS:
            nominal = NOMINAL_CAPABILITIES[f]
            value = getattr(self, f)
            scale = nominal if nominal else NOMINAL_CAPABILITIES["max_up"]
            out[f] = (value - nominal) / scale
        return out

    def flagged(self) -> bool:
        return any(abs(d) > FLAG_FRACTION for d in self.deviations().values())


def nominal_capabilities(legs: int) -> list[LegCapabilities]:
    """gaitd's default capabilities (docs/model.md section 3) for every leg."""
    return [LegCapabilities(**NOMINAL_CAPABILITIES) for _ in range(legs)]


def _speed_10_90(times: np.ndarray, travel: np.ndarray) -> float:
    """Mean speed between 10 % and 90 % of the final travel (the rise time a scope shows)."""
    final = travel[-1]
    if abs(final) < 1e-12:
        return 0.0
    frac = travel / final
    i10 = int(np.argmax(frac >= 0.1))
    i90 = int(np.argmax(frac >= 0.9))
    if i90 <= i10:
        return abs(final) / max(times[-1] - times[0], 1e-9)
    return 0.8 * abs(final) / (times[i90] - times[i10])


def _record(robot: Robot, leg: int, word: int, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    robot.set_activation(word)
    steps = round(seconds / robot.params.timestep)
    times = np.empty(steps)
    feet = np.empty((steps, 3))
    for i in range(steps):
        robot.step(1)
        times[i] = robot.time
        feet[i] = robot.foot_position(leg)
    return times, feet


def _round(value: float) -> float:
    return float(round(float(value), 1)) + 0.0


def measure_leg(robot: Robot, leg: int) -> LegCapabilities:
    """Fires the leg's lift wire, then its pull-back wire, and reads the foot's trajectory."""
    unit = METRES_PER_UNIT
    move = robot.params.move_seconds
    ground = robot.nominal_foot_height()
    robot.set_activation(0)
    robot.step(round(REST_SECONDS / robot.params.timestep))
    rest = robot.foot_position(leg)

    t_up, up = _record(robot, leg, 1 << (2 * leg), HOLD_SECONDS)
    t_dn, dn = _record(robot, leg, 0, HOLD_SECONDS)
    lifted_z = up[-1, 2]
    relaxed_z = dn[-1, 2]
    lift_travel = (lifted_z - rest[2]) / unit
    max_up = (lifted_z - ground) / unit
    max_down = (relaxed_z - ground) / unit
    if abs(lift_travel) < NO_TRAVEL_U:
        vertical_rate = 0.0
        # No vertical travel: the foot never changes contact, so the time does not matter.
        lift_time = NOMINAL_CAPABILITIES["lift_time"]
    else:
        rise = _speed_10_90(t_up, up[:, 2] - rest[2])
        fall = _speed_10_90(t_dn, lifted_z - dn[:, 2])
        vertical_rate = 0.5 * (rise + fall) * move / unit
        # The whole travel at the 10-90 % speed, lifting and lowering averaged, in moves.
        travel_m = abs(lifted_z - rest[2])
        lift_time = 0.5 * (travel_m / rise + travel_m / fall) / move

    robot.step(round(REST_SECONDS / robot.params.timestep))
    rest = robot.foot_position(leg)
    t_bk, bk = _record(robot, leg, 1 << (2 * leg + 1), HOLD_SECONDS)
    t_fw, fw = _record(robot, leg, 0, HOLD_SECONDS)
    back_y = bk[-1, 1]
    max_back = (rest[1] - back_y) / unit
    if abs(max_back) < NO_TRAVEL_U:
        horizontal_rate = 0.0
    else:
        pull = _speed_10_90(t_bk, rest[1] - bk[:, 1])
        ret = _speed_10_90(t_fw, fw[:, 1] - back_y)
        horizontal_rate = 0.5 * (pull + ret) * move / unit

    max_down = max(_round(max_down), 0.0)
    max_up = max(_round(max_up), max_down)
    return LegCapabilities(
        max_up=max_up,
        max_down=max_down,
        max_back=max(_round(max_back), 0.0),
        vertical_rate=max(_round(vertical_rate), 0.0),
        horizontal_rate=max(_round(horizontal_rate), 0.0),
        lift_time=float(round(float(lift_time), 2)) + 0.0,
    )


def calibrate(legs: int, damages: dict[int, LegDamage] | None = None) -> list[LegCapabilities]:
    """Every leg measured in turn, the others relaxed, on the stand."""
    robot = Robot(legs, dict(damages or {}), fixed=True)
    return [measure_leg(robot, leg) for leg in range(legs)]


def capability_toml(legs: int, measured: list[LegCapabilities]) -> str:
    """gaitd's capability file (docs/model.md section 10), every leg explicit."""
    lines = [
        "# Measured by gaitd_physics calibrate on the MuJoCo robot (docs/reality.md).",
        f"# Model units: 1 u = {METRES_PER_UNIT * 1000:g} mm of foot travel; rates in u per move.",
        f"legs = {legs}",
    ]
    for leg, caps in enumerate(measured):
        lines.append("")
        lines.append(f"[leg.{leg}]")
        for f in FIELDS:
            digits = 2 if f == "lift_time" else 1
            lines.append(f"{f} = {getattr(caps, f):.{digits}f}")
    return "\n".join(lines) + "\n"


# How long the relaxed robot stands on the bench before its sink is read: the contacts and the
# legs come to rest within a few tenths of a second (the body's speed is read back to show it).
SPRING_SETTLE_SECONDS = 1.0


@dataclass(frozen=True)
class SpringMeasurement:
    """The robot standing still on its feet on the bench (`measure_spring`): its compliance `s`
    (u) as the `sprung` reading takes it, and what it was read from, per leg (legs in the air
    carry 0 and sink nothing)."""

    spring_u: float
    # Each carrying foot's sink (u): how far below the floor its lowest point would be if the
    # contact were rigid and the leg held at its servo's target, with the body where it rests.
    sink_u: tuple[float, ...]
    # Of it, the contact's own penetration (u): the foot's lowest point below the floor.
    penetration_u: tuple[float, ...]
    # Each foot's share of the floor's normal force.
    shares: tuple[float, ...]
    carrying: int
    # The largest joint or body speed when read (m/s or rad/s): the robot stands still.
    speed: float

    def as_dict(self) -> dict[str, object]:
        return {
            "spring_u": self.spring_u,
            "sink_u": list(self.sink_u),
            "penetration_u": list(self.penetration_u),
            "shares": list(self.shares),
            "carrying": self.carrying,
            "speed": self.speed,
        }


def measure_spring(
    legs: int, damages: dict[int, LegDamage] | None = None, lifted: tuple[int, ...] = ()
) -> SpringMeasurement:
    """The `sprung` reading's compliance `s`, measured on the bench: the robot (of the current
    physics variant and these damages) stands relaxed on the floor, every wire off (or the lift
    wires of `lifted` on, to check the springs' linearity on fewer feet), for
    `SPRING_SETTLE_SECONDS`; then, for every foot the floor pushes on, its *sink* is read: the
    body's pose is kept, every joint is put where its servo holds it (the activation the wire
    has integrated to; rigid legs) and the foot's lowest point is read below the floor (a rigid
    contact would put it on the floor). That sink is the contact's penetration (MuJoCo's soft
    contact, `solref`/`solimp` at their defaults, about 90 % of it on the nominal robot; with the
    default pyramidal friction cone its softness grows with the friction coefficient squared, so
    the friction variants are other springs) plus the give of the lift hinge's servo under the
    foot's load (`servo_gain`), the two things that let the body down below where rigid feet
    would hold it; the swing hinge turns about the vertical and cannot.
    `s` is the sum of the sinks over the carrying feet, in u (1 u = `METRES_PER_UNIT`).

    Why that sum is `s`: the `sprung` reading's springs push with their penetration, and the
    forces hold the body, so they sum to `s` on any stance, level or not (on `n` level feet each
    sinks `s / n`); the sum of the sinks is the measured total penetration, which is what the
    reading's one parameter means. Nothing is fitted: it is one bench reading per robot, before
    and apart from any walk. What it does not measure, and the reading assumes, is that the
    springs are equal and linear: `shares` against `sink_u` shows how far they are (each foot's
    sink over its share is `s` for equal linear springs)."""
    robot = Robot(legs, dict(damages or {}))
    robot.reset()
    robot.set_activation(sum(1 << (2 * leg) for leg in lifted))
    robot.step(round(SPRING_SETTLE_SECONDS / robot.params.timestep))
    model, data = robot.model, robot.data
    rigid = mujoco.MjData(model)
    rigid.qpos[:] = data.qpos
    for actuator in range(model.nu):
        joint = model.actuator_trnid[actuator, 0]
        rigid.qpos[model.jnt_qposadr[joint]] = data.act[actuator]
    mujoco.mj_kinematics(model, rigid)
    loads = robot.foot_loads()
    total = sum(loads)
    radius = robot.params.foot_radius
    sink, penetration = [], []
    for leg in range(legs):
        geom = robot.feet[leg]
        carrying = loads[leg] > 0
        sink.append(
            -float(rigid.geom_xpos[geom][2] - radius) / METRES_PER_UNIT if carrying else 0.0
        )
        penetration.append(
            -float(data.geom_xpos[geom][2] - radius) / METRES_PER_UNIT if carrying else 0.0
        )
    return SpringMeasurement(
        spring_u=_round(sum(sink)),
        sink_u=tuple(sink),
        penetration_u=tuple(penetration),
        shares=tuple(load / total if total > 0 else 0.0 for load in loads),
        carrying=sum(load > 0 for load in loads),
        speed=float(np.abs(data.qvel).max()),
    )
