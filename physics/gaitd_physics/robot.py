"""The MuJoCo robot: MJCF built from the parameter table, Nitinol actuators, and body measurements.

Leg numbering and bits are gaitd's: even legs on the right front to back, odd legs on the left;
bit 2k lifts leg k, bit 2k+1 pulls it back. The body's forward axis is its local +y, right is +x.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import mujoco
import numpy as np

from .damage import HEALTHY, LegDamage
from .params import RobotParameters, parameters

# A body tilted more than this from upright has fallen over.
FALL_TILT_DEG = 60.0
# Sub-steps between samples of roll and pitch (their maxima are taken over these samples).
SAMPLE_STEPS = 10
# Height of the calibration stand above the bench.
CALIBRATION_STAND_M = 0.05


def _hip_y(p: RobotParameters, leg: int) -> float:
    segment = leg // 2
    return ((p.segments - 1) / 2.0 - segment) * p.segment_spacing


def _side(leg: int) -> float:
    """+1 for a right leg (even), -1 for a left leg (odd)."""
    return 1.0 if leg % 2 == 0 else -1.0


@dataclass(frozen=True)
class LegActuation:
    """One leg's actuators after damage: hinge travel (rad) and speeds (rad/s) each way."""

    lift_low: float
    lift_high: float
    lift_up_speed: float
    lift_down_speed: float
    swing_high: float
    swing_back_speed: float
    swing_return_speed: float


def leg_actuation(p: RobotParameters, damage: LegDamage) -> LegActuation:
    lift = p.lift_angle * damage.lift_amplitude
    lift_up = p.lift_angle / p.lift_time * damage.lift_amplitude * damage.rate
    lift_down = p.lift_angle / p.lower_time * damage.lift_amplitude * damage.rate
    lift_low = 0.0
    if damage.lift_frozen:
        lift_low = lift = p.lift_angle
        lift_up = lift_down = 0.0
    stroke = p.stroke_angle * damage.stroke * damage.swing_amplitude
    back = p.stroke_angle / p.pull_time * damage.swing_amplitude * damage.rate
    ret = p.stroke_angle / p.return_time * damage.swing_amplitude * damage.rate
    if damage.swing_dead:
        stroke, back, ret = 0.0, 0.0, 0.0
    return LegActuation(lift_low, lift, lift_up, lift_down, stroke, back, ret)


def mjcf(p: RobotParameters, actuation: list[LegActuation], fixed: bool = False) -> str:
    """The MJCF text. `fixed` mounts the body on a stand (no free joint): the calibration rig."""
    half_l, half_w, half_t = p.body_length / 2, p.body_width / 2, p.body_thickness / 2
    body_z = p.body_clearance + half_t
    drop = body_z - p.foot_radius
    leg_geom_mass = p.leg_mass * 0.8
    foot_mass = p.leg_mass * 0.2
    half_stroke = p.stroke_angle / 2
    legs_xml = []
    actuators_xml = []
    for leg in range(p.legs):
        side = _side(leg)
        a = actuation[leg]
        # The leg's frame is yawed forward by half the nominal stroke, so the relaxed foot sits
        # half a stroke ahead of the hip and the stroke is centred on the segment.
        yaw = side * half_stroke
        quat = f"{math.cos(yaw / 2):.9f} 0 0 {math.sin(yaw / 2):.9f}"
        foot = f"{side * p.hip_to_foot_lateral:.6f} 0 {-drop:.6f}"
        legs_xml.append(
            f"""
      <body name="leg{leg}" pos="{side * half_w:.6f} {_hip_y(p, leg):.6f} 0" quat="{quat}">
        <joint name="swing{leg}" type="hinge" axis="0 0 {-side:.0f}" armature="{p.armature}"
               damping="{p.joint_damping}"/>
        <joint name="lift{leg}" type="hinge" axis="0 {-side:.0f} 0" armature="{p.armature}"
               damping="{p.joint_damping}"/>
        <geom name="shank{leg}" type="capsule" fromto="0 0 0 {foot}" size="0.0005"
              mass="{leg_geom_mass}" contype="0" conaffinity="0"/>
        <geom name="foot{leg}" type="sphere" pos="{foot}" size="{p.foot_radius}"
              mass="{foot_mass}" contype="2" conaffinity="1" friction="{p.friction} 0.005 0.0001"/>
      </body>"""
        )
        lift_speed = max(a.lift_up_speed, a.lift_down_speed, 1e-9)
        swing_speed = max(a.swing_back_speed, a.swing_return_speed, 1e-9)
        actuators_xml.append(
            f"""
    <intvelocity name="lift{leg}" joint="lift{leg}" kp="{p.servo_gain}"
                 ctrlrange="{-lift_speed:.9f} {lift_speed:.9f}"
                 actrange="{a.lift_low:.9f} {a.lift_high:.9f}"/>
    <intvelocity name="pull{leg}" joint="swing{leg}" kp="{p.servo_gain}"
                 ctrlrange="{-swing_speed:.9f} {swing_speed:.9f}"
                 actrange="0 {a.swing_high:.9f}"/>"""
        )
    free = "" if fixed else '<freejoint name="root"/>'
    # On the calibration stand the body is held this far above the bench: no foot touches it.
    torso_z = body_z + (CALIBRATION_STAND_M if fixed else 0.0)
    body_mass = p.body_mass + p.payload_mass
    return f"""<mujoco model="stiquito{p.legs}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{p.timestep}" integrator="implicitfast" gravity="0 0 -9.81"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" contype="1" conaffinity="1"
          friction="{p.friction} 0.005 0.0001"/>
    <body name="torso" pos="0 0 {torso_z:.6f}">
      {free}
      <geom name="torso" type="box" size="{half_w:.6f} {half_l:.6f} {half_t:.6f}"
            mass="{body_mass}" contype="2" conaffinity="1"/>{"".join(legs_xml)}
    </body>
  </worldbody>
  <actuator>{"".join(actuators_xml)}
  </actuator>
</mujoco>
"""


@dataclass
class BodyPose:
    """Where the body is relative to its pose at the start of a run."""

    forward_m: float
    lateral_m: float
    heading_deg: float
    roll_deg: float
    pitch_deg: float
    position: tuple[float, float, float]


@dataclass
class Robot:
    """A simulated robot: one MuJoCo model and its state, stepped move by move."""

    legs: int
    damages: dict[int, LegDamage] = field(default_factory=dict)
    fixed: bool = False

    def __post_init__(self) -> None:
        self.params = parameters(self.legs)
        self.actuation = [
            leg_actuation(self.params, self.damages.get(leg, HEALTHY)) for leg in range(self.legs)
        ]
        self.model = mujoco.MjModel.from_xml_string(mjcf(self.params, self.actuation, self.fixed))
        self.data = mujoco.MjData(self.model)
        self.torso = self.model.body("torso").id
        self.floor = self.model.geom("floor").id
        self.feet = [self.model.geom(f"foot{leg}").id for leg in range(self.legs)]
        self.foot_leg = {geom: leg for leg, geom in enumerate(self.feet)}
        self.lift_joint_qpos = [
            self.model.jnt_qposadr[self.model.joint(f"lift{leg}").id] for leg in range(self.legs)
        ]
        self.activation = 0
        self.reset()

    def reset(self) -> None:
        """Every actuator relaxed (frozen joints where they are jammed), body at rest height."""
        mujoco.mj_resetData(self.model, self.data)
        for leg, a in enumerate(self.actuation):
            self.data.act[2 * leg] = a.lift_low
            self.data.qpos[self.lift_joint_qpos[leg]] = a.lift_low
        mujoco.mj_forward(self.model, self.data)
        self.set_activation(0)
        self._origin = np.array(self.data.xpos[self.torso])
        self._yaw0 = self._yaw()
        self.max_roll_deg = 0.0
        self.max_pitch_deg = 0.0
        self.fell = False

    def settle(self, seconds: float = 0.3) -> None:
        """Lets the relaxed robot come to rest on its feet, then takes that pose as the origin."""
        self.set_activation(0)
        self.step(round(seconds / self.params.timestep))
        self.mark_origin()

    def mark_origin(self) -> None:
        self._origin = np.array(self.data.xpos[self.torso])
        self._yaw0 = self._yaw()
        self.max_roll_deg = 0.0
        self.max_pitch_deg = 0.0
        self.fell = False

    def set_activation(self, word: int) -> None:
        """Latches an activation: each wire contracts (bit 1) or relaxes (bit 0) at its rate."""
        self.activation = word
        ctrl = self.data.ctrl
        for leg, a in enumerate(self.actuation):
            lift = (word >> (2 * leg)) & 1
            pull = (word >> (2 * leg + 1)) & 1
            ctrl[2 * leg] = a.lift_up_speed if lift else -a.lift_down_speed
            ctrl[2 * leg + 1] = a.swing_back_speed if pull else -a.swing_return_speed

    def step(self, steps: int) -> None:
        """Advances `steps` timesteps, tracking the largest roll and pitch and falls."""
        done = 0
        while done < steps:
            n = min(SAMPLE_STEPS, steps - done)
            mujoco.mj_step(self.model, self.data, nstep=n)
            done += n
            if not self.fixed:
                roll, pitch, tilt = self._attitude()
                self.max_roll_deg = max(self.max_roll_deg, abs(roll))
                self.max_pitch_deg = max(self.max_pitch_deg, abs(pitch))
                if tilt > FALL_TILT_DEG:
                    self.fell = True

    def move(self, word: int) -> None:
        """One move: the activation held for one move period."""
        self.set_activation(word)
        self.step(self.params.steps_per_move)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def _yaw(self) -> float:
        forward = self.data.xmat[self.torso].reshape(3, 3)[:, 1]
        return math.atan2(forward[1], forward[0])

    def _attitude(self) -> tuple[float, float, float]:
        """Roll (right side down positive), pitch (nose up positive), tilt of the up axis, deg."""
        r = self.data.xmat[self.torso].reshape(3, 3)
        roll = math.degrees(math.asin(max(-1.0, min(1.0, -r[2, 0]))))
        pitch = math.degrees(math.asin(max(-1.0, min(1.0, r[2, 1]))))
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, r[2, 2]))))
        return roll, pitch, tilt

    def pose(self) -> BodyPose:
        position = np.array(self.data.xpos[self.torso])
        delta = position - self._origin
        # Forward and right as they were at the origin (the body's initial heading).
        forward0 = np.array([math.cos(self._yaw0), math.sin(self._yaw0)])
        right0 = np.array([forward0[1], -forward0[0]])
        heading = math.degrees(self._yaw() - self._yaw0)
        heading = (heading + 180.0) % 360.0 - 180.0
        roll, pitch, _ = self._attitude()
        return BodyPose(
            forward_m=float(delta[:2] @ forward0),
            lateral_m=float(delta[:2] @ right0),
            heading_deg=heading,
            roll_deg=roll,
            pitch_deg=pitch,
            position=(float(position[0]), float(position[1]), float(position[2])),
        )

    def _floor_contacts(self) -> Iterator[tuple[int, int]]:
        """`(contact index, leg)` for every contact between a foot and the floor now."""
        for i in range(self.data.ncon):
            contact = self.data.contact[i]
            pair = (contact.geom1, contact.geom2)
            if self.floor in pair:
                other = pair[1] if pair[0] == self.floor else pair[0]
                if other in self.foot_leg:
                    yield i, self.foot_leg[other]

    def feet_down(self) -> list[int]:
        """Legs whose foot touches the floor now."""
        return sorted({leg for _, leg in self._floor_contacts()})

    def foot_loads(self) -> list[float]:
        """Each foot's normal force from the floor now (N), 0 for a foot in the air."""
        loads = [0.0] * self.legs
        wrench = np.zeros(6)
        for i, leg in self._floor_contacts():
            # The contact frame's first axis is the normal.
            mujoco.mj_contactForce(self.model, self.data, i, wrench)
            loads[leg] += float(wrench[0])
        return loads

    def nominal_foot_height(self) -> float:
        """A relaxed healthy foot's height below the torso centre, negative (metres)."""
        p = self.params
        return -(p.body_clearance + p.body_thickness / 2 - p.foot_radius)

    def foot_position(self, leg: int) -> np.ndarray:
        """A foot's centre in the torso's frame (metres)."""
        world = self.data.geom_xpos[self.feet[leg]] - self.data.xpos[self.torso]
        return self.data.xmat[self.torso].reshape(3, 3).T @ world
