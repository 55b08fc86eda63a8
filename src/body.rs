//! Body plans (six- and eight-legged), leg numbering and the fixed geometry every stance is judged on.
//!
//! Legs are numbered as in Parker et al.: even legs on the right side front to back (0, 2, 4, 6),
//! odd legs on the left (1, 3, 5, 7), so leg `2k` and leg `2k + 1` share segment `k`.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The most legs any body plan has; sizes fixed arrays in the hot paths.
pub const MAX_LEGS: usize = 8;

/// Which robot the model, the chromosomes and the wire formats describe.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum BodyPlan {
    /// Stiquito II: six legs, 12-bit activations.
    Six,
    /// The arachnid extension: eight legs, 16-bit activations.
    Eight,
}

/// A leg number or leg count that does not fit a body plan.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BodyError {
    #[error("unsupported leg count {0}: gaitd models 6 or 8 legs")]
    UnsupportedLegCount(u64),
    #[error("unknown leg {leg}: a {legs}-legged robot has legs 0 to {last}", last = legs - 1)]
    UnknownLeg { leg: u64, legs: usize },
}

/// Left or right of the body's long axis.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Side {
    Right,
    Left,
}

impl BodyPlan {
    pub const ALL: [BodyPlan; 2] = [BodyPlan::Six, BodyPlan::Eight];

    pub const fn legs(self) -> usize {
        match self {
            BodyPlan::Six => 6,
            BodyPlan::Eight => 8,
        }
    }

    /// Number of leg pairs (body segments), front to back.
    pub const fn segments(self) -> usize {
        self.legs() / 2
    }

    /// Bits in one activation word: two actuators per leg.
    pub const fn activation_bits(self) -> u32 {
        2 * self.legs() as u32
    }

    /// The word with every actuator bit of this body plan set.
    pub const fn activation_mask(self) -> u16 {
        ((1u32 << self.activation_bits()) - 1) as u16
    }

    /// Bit mask with one bit per leg (bit `leg`).
    pub const fn leg_mask(self) -> u16 {
        ((1u32 << self.legs()) - 1) as u16
    }

    pub fn from_legs(legs: u64) -> Result<Self, BodyError> {
        match legs {
            6 => Ok(BodyPlan::Six),
            8 => Ok(BodyPlan::Eight),
            other => Err(BodyError::UnsupportedLegCount(other)),
        }
    }

    /// Checks a leg number from outside (a measurement, a command line) against this plan.
    pub fn leg(self, leg: u64) -> Result<usize, BodyError> {
        if leg < self.legs() as u64 {
            Ok(leg as usize)
        } else {
            Err(BodyError::UnknownLeg {
                leg,
                legs: self.legs(),
            })
        }
    }

    pub const fn side(leg: usize) -> Side {
        if leg.is_multiple_of(2) {
            Side::Right
        } else {
            Side::Left
        }
    }

    /// Segment of a leg, 0 at the front.
    pub const fn segment(leg: usize) -> usize {
        leg / 2
    }

    /// Nominal foot position in half body-units: x to the right, y forward, the centre of gravity at
    /// the origin. The feet sit one unit either side of the axis and the segments one unit apart,
    /// centred on the centre of gravity, so every coordinate is a whole number of half-units and
    /// stability tests on them are exact.
    pub const fn foot_half_units(self, leg: usize) -> (i64, i64) {
        let x = match Self::side(leg) {
            Side::Right => 2,
            Side::Left => -2,
        };
        let segments = self.segments() as i64;
        // Segment k's y in half units: (segments - 1) - 2k, i.e. 2, 0, -2 for six legs and 3, 1, -1, -3
        // for eight.
        let y = (segments - 1) - 2 * Self::segment(leg) as i64;
        (x, y)
    }

    /// The bank indicator of Figure 7: +1 for a right leg, -1 for a left leg. Summed over the
    /// grounded legs it is zero when support is spread evenly side to side.
    pub const fn bank(self, leg: usize) -> i32 {
        match Self::side(leg) {
            Side::Right => 1,
            Side::Left => -1,
        }
    }

    /// The pitch indicator of Figure 7: the leg's position along the body, positive at the front
    /// (six legs: +1, 0, -1; eight legs: +3, +1, -1, -3). Summed over the grounded legs it is zero when
    /// support is spread evenly front to back.
    pub const fn pitch(self, leg: usize) -> i32 {
        let (_, y) = self.foot_half_units(leg);
        match self {
            BodyPlan::Six => (y / 2) as i32,
            BodyPlan::Eight => y as i32,
        }
    }

    /// The diagonally opposite leg (0 and 7, 3 and 4 for eight legs; 0 and 5 for six): together the
    /// two support the body about its centre of gravity, the paper's "balanced pair".
    pub const fn diagonal_partner(self, leg: usize) -> usize {
        self.legs() - 1 - leg
    }

    /// Legs adjacent to `leg`, as a leg mask: the legs in front and behind on the same side, and the
    /// leg opposite on the same segment. Used by the eight-legged neighbour inhibitors.
    pub const fn adjacent_legs(self, leg: usize) -> u16 {
        let mut mask = 1u16 << (leg ^ 1);
        if leg >= 2 {
            mask |= 1 << (leg - 2);
        }
        if leg + 2 < self.legs() {
            mask |= 1 << (leg + 2);
        }
        mask
    }
}

impl From<BodyPlan> for u8 {
    fn from(plan: BodyPlan) -> u8 {
        plan.legs() as u8
    }
}

impl TryFrom<u8> for BodyPlan {
    type Error = BodyError;
    fn try_from(legs: u8) -> Result<Self, BodyError> {
        BodyPlan::from_legs(legs as u64)
    }
}

impl fmt::Display for BodyPlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.legs())
    }
}

impl FromStr for BodyPlan {
    type Err = BodyError;
    fn from_str(text: &str) -> Result<Self, BodyError> {
        let legs: u64 = text
            .trim()
            .parse()
            .map_err(|_| BodyError::UnsupportedLegCount(u64::MAX))?;
        BodyPlan::from_legs(legs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figure_7_quadripod_stance_balances_bank_and_pitch() {
        let plan = BodyPlan::Eight;
        let stance = [0, 3, 4, 7];
        assert_eq!(stance.iter().map(|&l| plan.bank(l)).sum::<i32>(), 0);
        assert_eq!(stance.iter().map(|&l| plan.pitch(l)).sum::<i32>(), 0);
        assert_eq!(plan.diagonal_partner(0), 7);
        assert_eq!(plan.diagonal_partner(3), 4);
    }

    #[test]
    fn adjacency_is_symmetric_and_local() {
        for plan in BodyPlan::ALL {
            for a in 0..plan.legs() {
                for b in 0..plan.legs() {
                    let ab = plan.adjacent_legs(a) & (1 << b) != 0;
                    let ba = plan.adjacent_legs(b) & (1 << a) != 0;
                    assert_eq!(ab, ba, "{a} {b}");
                }
            }
        }
        assert_eq!(BodyPlan::Eight.adjacent_legs(0), 0b0110);
        assert_eq!(BodyPlan::Eight.adjacent_legs(3), 0b0010_0010 | 0b0100);
    }

    #[test]
    fn unknown_leg_names_the_leg() {
        let err = BodyPlan::Six.leg(6).unwrap_err();
        assert_eq!(
            err.to_string(),
            "unknown leg 6: a 6-legged robot has legs 0 to 5"
        );
    }
}
