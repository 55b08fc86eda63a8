//! Where the streamer is in the gait it plays, as the robot's controller would play it: the start
//! section once, then the iterative section forever. Pure position arithmetic, no I/O.

use crate::activation::Activation;
use crate::gait::Gait;

/// When a newly published gait takes over from the one playing.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SwitchPolicy {
    /// At the next section boundary: after the start section, or after a whole iterative pass, so
    /// the legs are where the new gait's start section expects a gait to leave them.
    CycleEnd,
    /// At the next tick, mid-cycle.
    Immediate,
}

impl SwitchPolicy {
    pub const fn name(self) -> &'static str {
        match self {
            SwitchPolicy::CycleEnd => "cycle_end",
            SwitchPolicy::Immediate => "immediate",
        }
    }
}

/// Position in a gait: which section, and the next activation's index in it.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct Playback {
    in_start: bool,
    index: usize,
}

impl Playback {
    /// Before the first activation of a gait's start section.
    pub const fn begin() -> Self {
        Playback {
            in_start: true,
            index: 0,
        }
    }

    /// Nothing of the current pass (start section or iterative pass) has been played: a new gait
    /// can take over here without cutting a cycle.
    pub const fn at_boundary(&self) -> bool {
        self.index == 0
    }

    pub const fn in_start(&self) -> bool {
        self.in_start
    }

    /// The activation to send now, advancing the position.
    pub fn next(&mut self, gait: &Gait) -> Activation {
        if self.in_start {
            if let Some(&activation) = gait.start().get(self.index) {
                self.index += 1;
                if self.index == gait.start().len() {
                    self.in_start = false;
                    self.index = 0;
                }
                return activation;
            }
            self.in_start = false;
            self.index = 0;
        }
        let iterative = gait.iterative();
        let activation = iterative[self.index % iterative.len()];
        self.index = (self.index + 1) % iterative.len();
        activation
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::BodyPlan;

    fn gait(start: &[u16], iterative: &[u16]) -> Gait {
        Gait::new(
            BodyPlan::Six,
            start.iter().map(|&w| Activation(w)).collect(),
            iterative.iter().map(|&w| Activation(w)).collect(),
        )
        .unwrap()
    }

    #[test]
    fn start_once_then_iterative_forever_with_boundaries() {
        let g = gait(&[1, 2], &[3, 4, 5]);
        let mut p = Playback::begin();
        let mut played = Vec::new();
        let mut boundaries = Vec::new();
        for i in 0..10 {
            if p.at_boundary() {
                boundaries.push(i);
            }
            played.push(p.next(&g).0);
        }
        assert_eq!(played, vec![1, 2, 3, 4, 5, 3, 4, 5, 3, 4]);
        assert_eq!(boundaries, vec![0, 2, 5, 8]);
    }

    #[test]
    fn empty_start_section_goes_straight_to_the_cycle() {
        let g = gait(&[], &[7]);
        let mut p = Playback::begin();
        assert!(p.at_boundary());
        assert_eq!(p.next(&g).0, 7);
        assert!(p.at_boundary() && !p.in_start());
    }
}
