"""The one parameter table both robots are built from, with where each value comes from."""

from __future__ import annotations

from dataclasses import dataclass

# Sources cited in the table (docs/reality.md repeats them).
MILLS_TR363 = (
    "Mills, Stiquito: a small, simple, inexpensive hexapod robot, "
    "Indiana University CS Technical Report 363a (1992)"
)
PARKER = "Parker et al., Generating Arachnid Robot Gaits with Cyclic Genetic Algorithms"
GAITD_MODEL = "gaitd's default capabilities (docs/model.md section 3) at the length scale below"
CHOSEN = "chosen here (no published value); see the note in docs/reality.md"


@dataclass(frozen=True)
class Parameter:
    name: str
    value: float
    unit: str
    source: str


@dataclass(frozen=True)
class RobotParameters:
    """Dimensions in metres, masses in kilograms, angles in radians, times in seconds."""

    legs: int
    body_length: float
    body_width: float
    body_thickness: float
    body_clearance: float
    body_mass: float
    payload_mass: float
    leg_mass: float
    foot_radius: float
    hip_to_foot_lateral: float
    segment_spacing: float
    lift_height: float
    stroke_length: float
    lift_time: float
    lower_time: float
    pull_time: float
    return_time: float
    friction: float
    timestep: float
    move_seconds: float
    armature: float
    servo_gain: float
    joint_damping: float

    @property
    def segments(self) -> int:
        return self.legs // 2

    @property
    def total_mass(self) -> float:
        return self.body_mass + self.payload_mass + self.legs * self.leg_mass

    @property
    def lift_angle(self) -> float:
        """Lift hinge angle that raises the foot by `lift_height` (foot on a lateral arm)."""
        import math

        return math.asin(self.lift_height / self.hip_to_foot_lateral)

    @property
    def stroke_angle(self) -> float:
        """Swing hinge angle that moves the foot back by `stroke_length`."""
        import math

        return 2.0 * math.asin(0.5 * self.stroke_length / self.hip_to_foot_lateral)

    @property
    def steps_per_move(self) -> int:
        return round(self.move_seconds / self.timestep)


# gaitd's model units: one model unit u is this many metres of foot travel, on both axes. The
# default capabilities (max_up 10 u, max_back 20 u, 10 u per move on both axes) then mean a 3 mm
# lift and a 6 mm stroke, each axis moving 3 mm per 100 ms move.
METRES_PER_UNIT = 0.0003

# Nominal capabilities in model units, as gaitd's embedded defaults.
NOMINAL_CAPABILITIES = {
    "max_up": 10.0,
    "max_down": 0.0,
    "max_back": 20.0,
    "vertical_rate": 10.0,
    "horizontal_rate": 10.0,
    "lift_time": 1.0,
}


def parameters(legs: int) -> RobotParameters:
    """The Stiquito II (six legs) or the arachnid extension (eight legs)."""
    if legs not in (6, 8):
        raise ValueError(f"legs = {legs}: the robots have 6 or 8 legs")
    # "a slightly longer body and two additional legs" (Parker): 70 mm instead of 60 mm, the four
    # leg pairs spread evenly over it (six legs: 20 mm apart, eight legs: 17.5 mm apart).
    body_length = 0.060 if legs == 6 else 0.070
    segment_spacing = 0.020 if legs == 6 else 0.0175
    return RobotParameters(
        legs=legs,
        body_length=body_length,
        body_width=0.020,
        body_thickness=0.006,
        body_clearance=0.012,
        body_mass=0.010 * legs / 6,
        payload_mass=0.020,
        leg_mass=0.0005,
        foot_radius=0.0015,
        hip_to_foot_lateral=0.025,
        segment_spacing=segment_spacing,
        lift_height=NOMINAL_CAPABILITIES["max_up"] * METRES_PER_UNIT,
        stroke_length=NOMINAL_CAPABILITIES["max_back"] * METRES_PER_UNIT,
        lift_time=0.1,
        lower_time=0.1,
        pull_time=0.2,
        return_time=0.2,
        friction=0.8,
        timestep=0.001,
        move_seconds=0.1,
        armature=2e-5,
        servo_gain=2.0,
        joint_damping=0.012,
    )


def table(legs: int) -> list[Parameter]:
    """The parameter table as documented, one row per value, with its source."""
    p = parameters(legs)
    mm, g, ms = 1000.0, 1000.0, 1000.0
    body_source = MILLS_TR363 + ": 60 mm long, 70 mm wide over the legs, 25 mm high, 10 g"
    return [
        Parameter("legs", p.legs, "", PARKER),
        Parameter(
            "body length",
            p.body_length * mm,
            "mm",
            body_source if legs == 6 else "'slightly longer body' (Parker): chosen +10 mm",
        ),
        Parameter("body width", p.body_width * mm, "mm", CHOSEN),
        Parameter("body thickness", p.body_thickness * mm, "mm", CHOSEN),
        Parameter("body clearance (belly above floor)", p.body_clearance * mm, "mm", CHOSEN),
        Parameter(
            "body mass",
            p.body_mass * g,
            "g",
            MILLS_TR363 + " (10 g robot)" + ("" if legs == 6 else ", scaled by 8/6"),
        ),
        Parameter(
            "payload (controller, IR receiver, battery)",
            p.payload_mass * g,
            "g",
            MILLS_TR363 + ": carries up to 50 g",
        ),
        Parameter("leg mass (each)", p.leg_mass * g, "g", CHOSEN),
        Parameter(
            "hip to foot, lateral",
            p.hip_to_foot_lateral * mm,
            "mm",
            MILLS_TR363 + ": 70 mm over the legs, 20 mm body",
        ),
        Parameter("segment spacing", p.segment_spacing * mm, "mm", "leg pairs spread evenly"),
        Parameter("foot radius", p.foot_radius * mm, "mm", CHOSEN),
        Parameter("lift height", p.lift_height * mm, "mm", GAITD_MODEL),
        Parameter(
            "stroke (foot travel back)",
            p.stroke_length * mm,
            "mm",
            GAITD_MODEL + "; " + MILLS_TR363 + " reports 2-3 mm strokes for one-actuator legs",
        ),
        Parameter("lift hinge range", p.lift_angle * 180 / 3.141592653589793, "deg", "derived"),
        Parameter("swing hinge range", p.stroke_angle * 180 / 3.141592653589793, "deg", "derived"),
        Parameter("Nitinol lift contraction (full lift)", p.lift_time * ms, "ms", GAITD_MODEL),
        Parameter("Nitinol lift relaxation (full lowering)", p.lower_time * ms, "ms", GAITD_MODEL),
        Parameter("Nitinol pull contraction (full stroke)", p.pull_time * ms, "ms", GAITD_MODEL),
        Parameter("Nitinol pull relaxation (full return)", p.return_time * ms, "ms", GAITD_MODEL),
        Parameter("foot-floor friction (sliding)", p.friction, "", CHOSEN),
        Parameter("timestep", p.timestep * ms, "ms", "MuJoCo; results drift above 2 ms"),
        Parameter("move (one activation)", p.move_seconds * ms, "ms", PARKER),
        Parameter("joint armature", p.armature, "kg m^2", "stability of 1 g legs at 1 ms steps"),
        Parameter("servo gain (wire stiffness)", p.servo_gain, "N m/rad", CHOSEN),
        Parameter("joint damping", p.joint_damping, "N m s/rad", "about critical for the gain"),
        Parameter("length scale (1 model unit)", METRES_PER_UNIT * mm, "mm", "this package"),
    ]
