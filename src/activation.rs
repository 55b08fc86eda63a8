//! One activation: the word a primitive robot controller latches onto its actuators for one move.
//!
//! **Integer form (used everywhere: model, IPC, serial frames, parallel-port pins, checkpoints).**
//! Bit `2k` is leg `k`'s vertical (lift) actuator and bit `2k + 1` its horizontal (pull-back)
//! actuator; 1 = contracted. The paper's text form lists the pairs leg 0 first, vertical before
//! horizontal, so character `i` of the text is bit `i` of the word: the text is the word written
//! least significant bit first. `100101101001` is therefore the word `0b1001_0110_1001` read
//! right to left, i.e. 0x969.

use crate::body::BodyPlan;
use serde::{Deserialize, Serialize};
use std::fmt;

/// An actuator word; only the low `2 * legs` bits are meaningful for a body plan.
#[derive(
    Copy, Clone, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
#[serde(transparent)]
pub struct Activation(pub u16);

/// Text that is not one activation of the expected body plan.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ActivationError {
    #[error("activation has {found} bits, a {legs}-legged robot needs {expected}")]
    WrongLength {
        found: usize,
        expected: usize,
        legs: usize,
    },
    #[error("activation bit {position} is {found:?}, expected 0 or 1")]
    NotABit { position: usize, found: String },
    #[error("activation word {word:#06x} sets bits beyond the {bits} of a {legs}-legged robot")]
    OutOfRange { word: u32, bits: u32, legs: usize },
}

impl Activation {
    /// Every actuator relaxed: legs lower under their springs and return forward. Safe to hold.
    pub const RELAX_ALL: Activation = Activation(0);

    /// Checks a word from outside (IPC, files) against a body plan.
    pub fn from_word(plan: BodyPlan, word: u32) -> Result<Self, ActivationError> {
        if word & !(plan.activation_mask() as u32) != 0 {
            return Err(ActivationError::OutOfRange {
                word,
                bits: plan.activation_bits(),
                legs: plan.legs(),
            });
        }
        Ok(Activation(word as u16))
    }

    pub const fn word(self) -> u16 {
        self.0
    }

    /// Whether the leg's lift actuator is contracted (the leg rises).
    pub const fn lifts(self, leg: usize) -> bool {
        self.0 >> (2 * leg) & 1 == 1
    }

    /// Whether the leg's pull actuator is contracted (the leg moves back).
    pub const fn pulls_back(self, leg: usize) -> bool {
        self.0 >> (2 * leg + 1) & 1 == 1
    }

    /// The leg's two bits as an action index: bit 0 vertical, bit 1 horizontal.
    pub const fn leg_action(self, leg: usize) -> usize {
        (self.0 >> (2 * leg) & 0b11) as usize
    }

    /// Builds a word from per-leg (lift, pull back) pairs, leg 0 first.
    pub fn from_legs(pairs: &[(bool, bool)]) -> Self {
        let mut word = 0u16;
        for (leg, &(lift, back)) in pairs.iter().enumerate() {
            word |= (lift as u16) << (2 * leg) | (back as u16) << (2 * leg + 1);
        }
        Activation(word)
    }

    /// Parses the compact text form (`100101101001`, spaces allowed between bits).
    pub fn parse(plan: BodyPlan, text: &str) -> Result<Self, ActivationError> {
        let mut word = 0u16;
        let mut count = 0usize;
        for token in text.split_whitespace() {
            for (offset, ch) in token.char_indices() {
                let position = count;
                let bit = match ch {
                    '0' => 0u16,
                    '1' => 1u16,
                    other => {
                        return Err(ActivationError::NotABit {
                            position,
                            found: other.to_string(),
                        });
                    }
                };
                let _ = offset;
                if count < plan.activation_bits() as usize {
                    word |= bit << count;
                }
                count += 1;
            }
        }
        if count != plan.activation_bits() as usize {
            return Err(ActivationError::WrongLength {
                found: count,
                expected: plan.activation_bits() as usize,
                legs: plan.legs(),
            });
        }
        Ok(Activation(word))
    }

    /// The paper's Figure 4 line: bits separated by single spaces, leg 0's pair first.
    pub fn to_spaced(self, plan: BodyPlan) -> String {
        let mut text = String::with_capacity(2 * plan.activation_bits() as usize);
        for bit in 0..plan.activation_bits() {
            if bit > 0 {
                text.push(' ');
            }
            text.push(if self.0 >> bit & 1 == 1 { '1' } else { '0' });
        }
        text
    }

    /// The compact text form, as the paper's prose writes activations.
    pub fn to_compact(self, plan: BodyPlan) -> String {
        (0..plan.activation_bits())
            .map(|bit| if self.0 >> bit & 1 == 1 { '1' } else { '0' })
            .collect()
    }

    /// Display helper bound to a body plan.
    pub fn display(self, plan: BodyPlan) -> impl fmt::Display {
        struct Shown(Activation, BodyPlan);
        impl fmt::Display for Shown {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(&self.0.to_compact(self.1))
            }
        }
        Shown(self, plan)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_tripod_phase_has_legs_1_2_5_pulling_and_0_3_4_lifting() {
        let a = Activation::parse(BodyPlan::Six, "100101101001").unwrap();
        assert_eq!(a.word(), 0x969);
        for leg in [1, 2, 5] {
            assert!(!a.lifts(leg) && a.pulls_back(leg), "leg {leg}");
        }
        for leg in [0, 3, 4] {
            assert!(a.lifts(leg) && !a.pulls_back(leg), "leg {leg}");
        }
        assert_eq!(a.to_compact(BodyPlan::Six), "100101101001");
        assert_eq!(a.to_spaced(BodyPlan::Six), "1 0 0 1 0 1 1 0 1 0 0 1");
    }

    #[test]
    fn parse_rejects_wrong_length_and_non_bits() {
        assert!(matches!(
            Activation::parse(BodyPlan::Six, "1001"),
            Err(ActivationError::WrongLength { found: 4, .. })
        ));
        assert!(matches!(
            Activation::parse(BodyPlan::Six, "10010110100x"),
            Err(ActivationError::NotABit { position: 11, .. })
        ));
        assert!(Activation::from_word(BodyPlan::Six, 0x1000).is_err());
        assert!(Activation::from_word(BodyPlan::Eight, 0xffff).is_ok());
    }
}
