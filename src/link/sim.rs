//! The simulated robot: runs the walking model on the streamed activations, so that gaitd runs
//! with no hardware and shows how far the robot walked and how stably. The embedded default
//! driver.

use crate::activation::Activation;
use crate::link::{LinkError, RobotDriver};
use crate::model::{Model, RobotState, ticks_to_units};
use crate::published::DriverState;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// What the simulated robot has done so far.
#[derive(Copy, Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimSnapshot {
    /// Activations applied (relax-all included).
    pub moves: u64,
    /// Body movement forward: each move's mean backward movement of the grounded feet while the
    /// stance is stable (model units).
    pub distance: f64,
    /// Sum of the model's per-move scores (distance less the balance and asymmetry deductions):
    /// `score / moves` is the fitness of what was actually streamed.
    pub score: f64,
    /// Grounded legs after the last move (bit = leg).
    pub stance: u16,
    /// Whether that stance is statically stable.
    pub stable: bool,
    /// Its stability margin (body units).
    pub margin: f64,
    /// Moves that ended in an unstable stance.
    pub unstable_moves: u64,
}

/// Lock-free counters the sim writes and the daemon reads; each field is individually current.
#[derive(Debug, Default)]
struct SimShared {
    moves: AtomicU64,
    distance_bits: AtomicU64,
    score_bits: AtomicU64,
    /// stance (16 bits) | stable << 16
    stance: AtomicU64,
    margin_bits: AtomicU64,
    unstable_moves: AtomicU64,
}

/// The daemon's view of the simulated robot.
#[derive(Clone, Debug)]
pub struct SimHandle {
    shared: Arc<SimShared>,
}

impl SimHandle {
    pub fn snapshot(&self) -> SimSnapshot {
        let s = &self.shared;
        let stance = s.stance.load(Ordering::Relaxed);
        SimSnapshot {
            moves: s.moves.load(Ordering::Relaxed),
            distance: f64::from_bits(s.distance_bits.load(Ordering::Relaxed)),
            score: f64::from_bits(s.score_bits.load(Ordering::Relaxed)),
            stance: stance as u16,
            stable: stance >> 16 & 1 == 1,
            margin: f64::from_bits(s.margin_bits.load(Ordering::Relaxed)),
            unstable_moves: s.unstable_moves.load(Ordering::Relaxed),
        }
    }
}

pub struct SimRobot {
    model: Model,
    state: RobotState,
    stance: u16,
    moves: u64,
    distance: f64,
    score_ticks: i64,
    unstable_moves: u64,
    shared: Arc<SimShared>,
}

impl SimRobot {
    /// A robot standing relaxed, walking as `model` says.
    pub fn new(model: Model) -> (Self, SimHandle) {
        let shared = Arc::new(SimShared::default());
        let robot = SimRobot {
            state: model.initial_state(),
            stance: model.initial_stance(),
            model,
            moves: 0,
            distance: 0.0,
            score_ticks: 0,
            unstable_moves: 0,
            shared: shared.clone(),
        };
        robot.publish();
        (robot, SimHandle { shared })
    }

    fn publish(&self) {
        let s = &self.shared;
        let info = self.model.stance(self.stance);
        s.moves.store(self.moves, Ordering::Relaxed);
        s.distance_bits
            .store(self.distance.to_bits(), Ordering::Relaxed);
        s.score_bits.store(
            ticks_to_units(self.score_ticks).to_bits(),
            Ordering::Relaxed,
        );
        s.stance.store(
            self.stance as u64 | (info.stable as u64) << 16,
            Ordering::Relaxed,
        );
        s.margin_bits
            .store(info.margin.to_bits(), Ordering::Relaxed);
        s.unstable_moves
            .store(self.unstable_moves, Ordering::Relaxed);
    }
}

impl RobotDriver for SimRobot {
    fn name(&self) -> &str {
        "sim"
    }

    fn state(&self) -> DriverState {
        DriverState::Connected
    }

    fn activation_bits(&self) -> u32 {
        self.model.plan().activation_bits()
    }

    fn write(&mut self, activation: Activation) -> Result<(), LinkError> {
        let legs = self.model.plan().legs();
        let mut back_before = [0f64; crate::body::MAX_LEGS];
        for (leg, back) in back_before.iter_mut().enumerate().take(legs) {
            *back = self.model.leg_position(leg, &self.state).1;
        }
        self.score_ticks += self
            .model
            .step(&mut self.state, &mut self.stance, activation, 0);
        let info = self.model.stance(self.stance);
        if info.stable {
            let (mut moved, mut grounded) = (0.0, 0u32);
            for (leg, before) in back_before.iter().enumerate().take(legs) {
                if self.stance >> leg & 1 == 1 {
                    moved += self.model.leg_position(leg, &self.state).1 - before;
                    grounded += 1;
                }
            }
            if grounded > 0 {
                self.distance += moved / grounded as f64;
            }
        } else {
            self.unstable_moves += 1;
        }
        self.moves += 1;
        self.publish();
        Ok(())
    }

    fn reconnect(&mut self) -> Result<(), LinkError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::BodyPlan;
    use crate::capabilities::Capabilities;
    use crate::gait::reference;

    #[test]
    fn the_sim_walks_the_tripod_as_the_model_scores_it() {
        let model = Model::paper(&Capabilities::defaults(BodyPlan::Six)).unwrap();
        let tripod = reference::tripod();
        let expected = model.evaluate_sections(tripod.start(), tripod.iterative(), 100, 0);
        let (mut robot, handle) = SimRobot::new(model);
        for activation in tripod.activations(100) {
            robot.write(activation).unwrap();
        }
        let snapshot = handle.snapshot();
        assert_eq!(snapshot.moves, 100);
        assert!((snapshot.score / 100.0 - expected.fitness()).abs() < 1e-9);
        // The tripod has no deductions at defaults, so distance equals the score.
        assert!(snapshot.distance >= snapshot.score - 1e-9);
        assert!(snapshot.distance > 900.0, "{snapshot:?}");
        assert!(snapshot.stable && snapshot.unstable_moves == 0);
        assert_eq!(robot.activation_bits(), 12);
    }

    /// The daemon's sim robot walks as the configured `[robot] model` scores: `open_driver` used
    /// to build it on version 2 whatever the configuration said.
    #[test]
    fn the_opened_sim_follows_the_given_walking_model() {
        let caps = Capabilities::defaults(BodyPlan::Six);
        let tripod = reference::tripod();
        for model in [Model::paper(&caps).unwrap(), Model::new(&caps).unwrap()] {
            let expected = model.evaluate_sections(tripod.start(), tripod.iterative(), 100, 0);
            let mut opened =
                crate::link::open_driver(&crate::link::DriverSettings::Sim, &caps, model.weights())
                    .unwrap();
            for activation in tripod.activations(100) {
                opened.driver.write(activation).unwrap();
            }
            let snapshot = opened.sim.unwrap().snapshot();
            assert!((snapshot.score / 100.0 - expected.fitness()).abs() < 1e-9);
        }
    }

    #[test]
    fn lifting_every_leg_is_unstable_and_goes_nowhere() {
        let model = Model::paper(&Capabilities::defaults(BodyPlan::Six)).unwrap();
        let (mut robot, handle) = SimRobot::new(model);
        robot.write(Activation(0b0101_0101_0101)).unwrap();
        let snapshot = handle.snapshot();
        assert!(!snapshot.stable);
        assert_eq!(snapshot.stance, 0);
        assert_eq!((snapshot.unstable_moves, snapshot.distance), (1, 0.0));
    }
}
