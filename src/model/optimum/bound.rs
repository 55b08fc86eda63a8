//! Upper bounds on the long-run average score, for state graphs too large to solve exactly, and the
//! best gait known there.

use super::{Gain, NotExact, long_run_gain};
use crate::gait::{Gait, reference};
use crate::model::Model;

/// An upper bound on every cyclic gait's long-run average, in ticks per move.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UpperBound {
    /// No move scores more than the largest one-move backward movement of any leg.
    pub per_move_ticks: i64,
}

impl UpperBound {
    /// The tightest of the bounds.
    pub fn ticks(&self) -> i64 {
        self.per_move_ticks
    }

    pub fn fitness(&self) -> f64 {
        crate::model::ticks_to_units(self.ticks())
    }
}

/// The answer for a model without an exact solution: the bound and the best gait known.
#[derive(Clone, Debug)]
pub struct Bounded {
    pub reason: NotExact,
    pub bound: UpperBound,
    pub best_known: Gait,
    pub best_known_gain: Gain,
    /// Where the best known gait came from.
    pub best_known_source: String,
}

impl Bounded {
    /// The best known gait meets the bound, so it is optimal.
    pub fn certified(&self) -> bool {
        self.best_known_gain.reaches(self.bound.ticks())
    }
}

pub fn upper_bound(model: &Model) -> UpperBound {
    UpperBound {
        per_move_ticks: model.per_move_bound_ticks(),
    }
}

/// The best of the reference gaits of the model's body plan, by long-run average.
pub fn best_known(model: &Model) -> (String, Gait, Gain) {
    let candidates: Vec<(&str, Gait)> = match model.plan() {
        crate::body::BodyPlan::Six => vec![("tripod", reference::tripod())],
        crate::body::BodyPlan::Eight => vec![
            ("quadripod", reference::quadripod()),
            ("wave", reference::wave()),
        ],
    };
    candidates
        .into_iter()
        .map(|(name, gait)| {
            let gain = long_run_gain(model, gait.start(), gait.iterative(), 0);
            (name.to_string(), gait, gain)
        })
        .max_by(|a, b| a.2.cmp_exact(&b.2))
        .expect("every body plan has reference gaits")
}

pub(super) fn bounded(model: &Model, reason: NotExact) -> Bounded {
    let (best_known_source, best_known, best_known_gain) = best_known(model);
    Bounded {
        reason,
        bound: upper_bound(model),
        best_known,
        best_known_gain,
        best_known_source,
    }
}
