//! The certified yardstick of anytime learning, sans IO: for one model, the exact 100-move
//! optimum (the CGA's fitness) and the long-run optimum with their witness gaits, or upper bounds
//! where the state graph is too large (docs/anytime.md). The caller supplies the stop hook (the
//! daemon's solver thread backs it with its cancellation flag and CPU pacing); nothing here has a
//! clock or a thread of its own beyond the solver's scoped workers.

use crate::gait::Gait;
use crate::model::optimum::{
    Gain, OptimumError, OptimumLimits, ProgressHook, StopHook, solve_horizon_unless, upper_bound,
};
use crate::model::{Evaluation, Model, ScoringTables, TICKS_PER_UNIT};
use crate::setting;
use std::collections::VecDeque;

crate::float_range!(
    /// From 1 %: the solver sleeps between slices of work to keep its share.
    solver_cpu_share, 0.01, 1.0, "a share of one core per solver thread");

/// `[solver]`: the background computation of the certified optimum (docs/anytime.md).
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSettings {
    /// Off: nothing is certified, status shows `optimum_state` off, the CGA alone learns.
    pub enabled: bool,
    /// Worker threads of each pass (results do not depend on it).
    #[serde(deserialize_with = "setting::int::<_, usize, 1, 64>")]
    pub threads: usize,
    /// Share of one core each worker may use.
    #[serde(deserialize_with = "solver_cpu_share")]
    pub cpu_share: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            enabled: true,
            // Both cores of the reference machine: a certificate is a finite burst of work per
            // model version, run 10 nice levels down, and two workers halve the time to it.
            threads: 2,
            cpu_share: 1.0,
        }
    }
}

/// The best total over the CGA's horizon.
#[derive(Clone, Debug, PartialEq)]
pub enum HorizonYardstick {
    /// The exact optimum and a gait that scores it.
    Exact {
        evaluation: Evaluation,
        witness: Gait,
    },
    /// No exact solution: no gait scores more than `total_ticks` over `moves` moves.
    Bound { moves: u32, total_ticks: i64 },
}

/// The best long-run average of any cyclic gait.
#[derive(Clone, Debug, PartialEq)]
pub enum LongRunYardstick {
    Exact {
        gain: Gain,
        witness: Gait,
    },
    /// No cyclic gait averages more than this many ticks per move.
    Bound {
        ticks_per_move: i64,
    },
}

/// What the solver knows of one model.
#[derive(Clone, Debug, PartialEq)]
pub struct Certificate {
    pub horizon: HorizonYardstick,
    pub long_run: LongRunYardstick,
}

impl Certificate {
    /// Both figures are exact optima (not bounds).
    pub fn exact(&self) -> bool {
        matches!(self.horizon, HorizonYardstick::Exact { .. })
    }

    /// The 100-move optimum (or its bound), u per move.
    pub fn horizon_fitness(&self) -> f64 {
        match &self.horizon {
            HorizonYardstick::Exact { evaluation, .. } => evaluation.fitness(),
            HorizonYardstick::Bound { moves, total_ticks } => {
                *total_ticks as f64 / (*moves as f64 * TICKS_PER_UNIT as f64)
            }
        }
    }

    /// The long-run optimum (or its bound), u per move.
    pub fn long_run_fitness(&self) -> f64 {
        match &self.long_run {
            LongRunYardstick::Exact { gain, .. } => gain.fitness(),
            LongRunYardstick::Bound { ticks_per_move } => {
                *ticks_per_move as f64 / TICKS_PER_UNIT as f64
            }
        }
    }

    /// The exact 100-move optimum in ticks, when known.
    pub fn horizon_ticks(&self) -> Option<i64> {
        match &self.horizon {
            HorizonYardstick::Exact { evaluation, .. } => Some(evaluation.total_ticks),
            HorizonYardstick::Bound { .. } => None,
        }
    }

    /// The most any gait scores over the horizon, in ticks: the exact optimum, or the upper
    /// bound. A gait that reaches it is optimal on this model either way.
    pub fn horizon_ceiling_ticks(&self) -> i64 {
        match &self.horizon {
            HorizonYardstick::Exact { evaluation, .. } => evaluation.total_ticks,
            HorizonYardstick::Bound { total_ticks, .. } => *total_ticks,
        }
    }

    /// The witness gaits, the 100-move one first (it is what the CGA's fitness rewards).
    pub fn witnesses(&self) -> Vec<&Gait> {
        let mut gaits = Vec::new();
        if let HorizonYardstick::Exact { witness, .. } = &self.horizon {
            gaits.push(witness);
        }
        if let LongRunYardstick::Exact { witness, .. } = &self.long_run {
            gaits.push(witness);
        }
        gaits
    }
}

/// The certificate of `model` over `moves` moves: the exact 100-move optimum first (what the
/// learner can use), then the long-run optimum, read off the 100-move optimum's repeating value
/// functions when they repeat within the horizon (policy iteration otherwise). Where either has
/// no exact solution within `limits` (or does not converge), both are replaced by upper bounds:
/// per move, the largest one-move score (valid over any horizon), and the duty-factor bound for
/// the long run. While the 100-move optimum is computed, `progress` gets each interim gait that
/// beats the ones before it and each tighter bound. Only `Err(OptimumError::Stopped)` (from
/// `stop`) or an invalid witness is an error.
pub fn certify(
    model: &Model,
    moves: u32,
    limits: &OptimumLimits,
    stop: StopHook,
    progress: Option<ProgressHook>,
) -> Result<Certificate, OptimumError> {
    let bounded = || {
        let bound = upper_bound(model);
        Certificate {
            horizon: HorizonYardstick::Bound {
                moves,
                total_ticks: bound.per_move_ticks * moves as i64,
            },
            long_run: LongRunYardstick::Bound {
                ticks_per_move: bound.ticks(),
            },
        }
    };
    let horizon = match solve_horizon_unless(model, moves, limits, stop, progress) {
        Ok(Ok(horizon)) => horizon,
        Ok(Err(_)) | Err(OptimumError::NotConverged { .. }) => return Ok(bounded()),
        Err(error) => return Err(error),
    };
    Ok(Certificate {
        horizon: HorizonYardstick::Exact {
            evaluation: horizon.evaluation,
            witness: horizon.witness,
        },
        long_run: LongRunYardstick::Exact {
            gain: horizon.long_run.gain,
            witness: horizon.long_run.witness,
        },
    })
}

/// Certificates a [`CertificateCache`] keeps by default: one per model a robot goes back and forth
/// between (healthy, a leg that comes and goes); a few kilobytes each.
pub const CACHED_CERTIFICATES: usize = 8;

/// The certificates of the models most recently certified, by their scoring tables and horizon:
/// a certificate depends on nothing else (for fixed limits), so a model that scores as one seen
/// before (a repaired leg, a fault that comes and goes, a re-measurement within a quantum) is
/// certified at once instead of by a new solve. The caller keeps one per set of limits.
#[derive(Debug)]
pub struct CertificateCache {
    capacity: usize,
    /// Most recently used first.
    entries: VecDeque<(ScoringTables, u32, Certificate)>,
}

impl CertificateCache {
    /// A cache of at most `capacity` certificates (0 keeps none).
    pub fn new(capacity: usize) -> CertificateCache {
        CertificateCache {
            capacity,
            entries: VecDeque::with_capacity(capacity),
        }
    }

    /// The certificate of a model scoring as `model` over `moves` moves, if one is kept; it
    /// becomes the most recently used.
    pub fn get(&mut self, model: &Model, moves: u32) -> Option<Certificate> {
        let tables = model.scoring_tables();
        let at = self
            .entries
            .iter()
            .position(|(kept, kept_moves, _)| *kept_moves == moves && *kept == tables)?;
        let entry = self.entries.remove(at)?;
        let certificate = entry.2.clone();
        self.entries.push_front(entry);
        Some(certificate)
    }

    /// Keeps `certificate` as that of `model` over `moves` moves, dropping the least recently
    /// used one beyond the capacity.
    pub fn insert(&mut self, model: &Model, moves: u32, certificate: Certificate) {
        if self.capacity == 0 {
            return;
        }
        let tables = model.scoring_tables();
        self.entries
            .retain(|(kept, kept_moves, _)| !(*kept_moves == moves && *kept == tables));
        self.entries.push_front((tables, moves, certificate));
        self.entries.truncate(self.capacity);
    }

    /// Certificates kept.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::BodyPlan;
    use crate::capabilities::Capabilities;
    use crate::model::MOVES_PER_EVALUATION;

    /// Model version 2 on six legs whose stroke takes one move (`max_back` 10): 4,096 states, so
    /// a debug build certifies it in seconds (the defaults' 46,656 take about 15 s there).
    fn short_strokes() -> Model {
        let short = crate::capabilities::LegPatch {
            max_back: Some(10.0),
            ..Default::default()
        };
        let caps = Capabilities::defaults(BodyPlan::Six)
            .patched(crate::capabilities::LegSelector::All, &short)
            .unwrap();
        Model::new(&caps).unwrap()
    }

    #[test]
    fn the_healthy_hexapod_is_certified_exactly_and_its_witness_scores_the_optimum() {
        let model = short_strokes();
        let certificate = certify(
            &model,
            MOVES_PER_EVALUATION,
            &OptimumLimits::default(),
            &|| false,
            None,
        )
        .unwrap();
        assert!(certificate.exact());
        let witness = certificate.witnesses()[0];
        let evaluation = model.evaluate_sections(
            witness.start(),
            witness.iterative(),
            MOVES_PER_EVALUATION,
            0,
        );
        assert_eq!(Some(evaluation.total_ticks), certificate.horizon_ticks());
        assert!(certificate.horizon_fitness() >= certificate.long_run_fitness());
    }

    #[test]
    fn beyond_the_limits_both_figures_are_bounds_above_any_gait() {
        let model = short_strokes();
        let tiny = OptimumLimits {
            max_pass_moves: 1,
            ..OptimumLimits::default()
        };
        let certificate = certify(&model, MOVES_PER_EVALUATION, &tiny, &|| false, None).unwrap();
        assert!(!certificate.exact());
        assert!(certificate.witnesses().is_empty());
        let exact = certify(
            &model,
            MOVES_PER_EVALUATION,
            &OptimumLimits::default(),
            &|| false,
            None,
        )
        .unwrap();
        assert!(certificate.horizon_fitness() >= exact.horizon_fitness());
        assert!(certificate.long_run_fitness() >= exact.long_run_fitness());
    }

    fn with_leg_zero(patch: crate::capabilities::LegPatch) -> Model {
        let caps = Capabilities::defaults(BodyPlan::Six)
            .patched(crate::capabilities::LegSelector::One(0), &patch)
            .unwrap();
        Model::new(&caps).unwrap()
    }

    fn bound_of(model: &Model) -> Certificate {
        let tiny = OptimumLimits {
            max_pass_moves: 1,
            ..OptimumLimits::default()
        };
        certify(model, MOVES_PER_EVALUATION, &tiny, &|| false, None).unwrap()
    }

    #[test]
    fn the_cache_answers_for_a_model_that_scores_alike_and_only_for_it() {
        use crate::capabilities::LegPatch;
        let healthy = Model::new(&Capabilities::defaults(BodyPlan::Six)).unwrap();
        // Below a quantum (0.001 u) the capability differs but the automata do not.
        let remeasured = with_leg_zero(LegPatch {
            max_back: Some(20.0004),
            ..Default::default()
        });
        assert_ne!(healthy.capabilities(), remeasured.capabilities());
        let short = with_leg_zero(LegPatch {
            max_back: Some(10.0),
            ..Default::default()
        });
        let mut cache = CertificateCache::new(2);
        assert!(cache.is_empty());
        cache.insert(&healthy, MOVES_PER_EVALUATION, bound_of(&healthy));
        assert_eq!(
            cache.get(&remeasured, MOVES_PER_EVALUATION),
            Some(bound_of(&healthy))
        );
        assert_eq!(cache.get(&short, MOVES_PER_EVALUATION), None);
        assert_eq!(cache.get(&healthy, 50), None, "another horizon");
        // A second insert of the same model replaces its entry.
        cache.insert(&remeasured, MOVES_PER_EVALUATION, bound_of(&healthy));
        assert_eq!(cache.len(), 1);
    }

    #[test]
    fn the_cache_drops_the_least_recently_used_certificate() {
        use crate::capabilities::LegPatch;
        let models: Vec<Model> = [20.0, 15.0, 10.0]
            .into_iter()
            .map(|max_back| {
                with_leg_zero(LegPatch {
                    max_back: Some(max_back),
                    ..Default::default()
                })
            })
            .collect();
        let mut cache = CertificateCache::new(2);
        cache.insert(&models[0], MOVES_PER_EVALUATION, bound_of(&models[0]));
        cache.insert(&models[1], MOVES_PER_EVALUATION, bound_of(&models[1]));
        // Using the first makes the second the least recently used.
        assert!(cache.get(&models[0], MOVES_PER_EVALUATION).is_some());
        cache.insert(&models[2], MOVES_PER_EVALUATION, bound_of(&models[2]));
        assert_eq!(cache.len(), 2);
        assert!(cache.get(&models[1], MOVES_PER_EVALUATION).is_none());
        assert!(cache.get(&models[0], MOVES_PER_EVALUATION).is_some());
        assert!(cache.get(&models[2], MOVES_PER_EVALUATION).is_some());
        let mut none = CertificateCache::new(0);
        none.insert(&models[0], MOVES_PER_EVALUATION, bound_of(&models[0]));
        assert!(none.get(&models[0], MOVES_PER_EVALUATION).is_none());
    }

    #[test]
    fn a_stop_is_an_error_not_a_bound() {
        let model = Model::new(&Capabilities::defaults(BodyPlan::Six)).unwrap();
        let stopped = certify(
            &model,
            MOVES_PER_EVALUATION,
            &OptimumLimits::default(),
            &|| true,
            None,
        );
        assert!(matches!(stopped, Err(OptimumError::Stopped)));
    }
}
