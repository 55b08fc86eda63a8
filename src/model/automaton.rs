//! The finite automaton of one actuator axis: every position the leg can reach on it, and where
//! each command (contract, relax) takes it.
//!
//! A position is always the last clamp point (either end of the axis) plus or minus whole steps of
//! the rate, so the reachable set is finite for any rates, not only for extents that are whole
//! multiples of the rate. Positions are held in milli-units (quanta), so they are compared exactly.

use crate::capabilities::QUANTA_PER_UNIT;

/// Most positions one axis may have; the product of a leg's two axes must fit a `u8` state.
pub const MAX_AXIS_POSITIONS: usize = 15;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Axis {
    /// Reachable positions in quanta, in discovery order; index 0 is the relaxed start.
    pub positions: Vec<i64>,
    /// `next[index][command]`: command 1 contracts (towards `high`), 0 relaxes (towards `low`).
    pub next: Vec<[u8; 2]>,
}

/// The axis has more reachable positions than the model's tables allow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TooManyPositions;

impl Axis {
    /// Builds the automaton of an axis from `low` to `high` moving `rate` per move, starting relaxed
    /// at `low`. All values in quanta.
    pub fn build(low: i64, high: i64, rate: i64) -> Result<Axis, TooManyPositions> {
        debug_assert!(low <= high && rate >= 0);
        let mut positions = vec![low];
        let mut next: Vec<[u8; 2]> = Vec::new();
        let mut frontier = 0;
        while frontier < positions.len() {
            let here = positions[frontier];
            let relaxed = (here - rate).max(low);
            let contracted = (here + rate).min(high);
            let mut targets = [0u8; 2];
            for (command, target) in [(0usize, relaxed), (1usize, contracted)] {
                let index = match positions.iter().position(|&p| p == target) {
                    Some(index) => index,
                    None => {
                        if positions.len() == MAX_AXIS_POSITIONS {
                            return Err(TooManyPositions);
                        }
                        positions.push(target);
                        positions.len() - 1
                    }
                };
                targets[command] = index as u8;
            }
            next.push(targets);
            frontier += 1;
        }
        Ok(Axis { positions, next })
    }

    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Position in model units, for traces and display.
    pub fn units(&self, index: usize) -> f64 {
        self.positions[index] as f64 / QUANTA_PER_UNIT as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_multiples_give_a_lattice() {
        let axis = Axis::build(0, 20_000, 10_000).unwrap();
        assert_eq!(axis.positions, vec![0, 10_000, 20_000]);
        assert_eq!(axis.next[0], [0, 1]);
        assert_eq!(axis.next[2], [1, 2]);
    }

    #[test]
    fn fractional_rates_stay_finite() {
        let axis = Axis::build(0, 3_500, 1_200).unwrap();
        let mut sorted = axis.positions.clone();
        sorted.sort();
        assert_eq!(sorted, vec![0, 1_100, 1_200, 2_300, 2_400, 3_500]);
    }

    #[test]
    fn zero_rate_is_a_single_position() {
        let axis = Axis::build(0, 10_000, 0).unwrap();
        assert_eq!(axis.positions, vec![0]);
        assert_eq!(axis.next, vec![[0, 0]]);
    }

    #[test]
    fn tiny_rates_are_refused() {
        assert_eq!(Axis::build(0, 1_000_000, 1), Err(TooManyPositions));
    }
}
