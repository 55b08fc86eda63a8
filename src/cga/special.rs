//! The special operators of section 4.5: gene-by-gene evaluation (a clean-up of one individual from
//! its move-by-move scores) and the inhibitor/coordinator depth-first search (a bit-flip hill climb
//! on the control genes).

use super::chromosome::{
    Chromosome, FixedChromosome, Gene, VariableChromosome, coordinator_bits, inhibitor_bits,
    random_activation,
};
use super::config::{GeneEvalConfig, VariableConfig};
use super::fitness::Evaluator;
use super::operators::{flip_one_bit, leg_shift, leg_swap, mutate_repetitions};
use crate::activation::Activation;
use crate::body::BodyPlan;
use crate::model::Model;
use rand::RngExt;
use rand_pcg::Pcg64;

/// Gene-by-gene evaluation thresholds in ticks per move.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct CleanupThresholds {
    pub eliminate_below: i64,
    pub good_at_least: i64,
    pub trim_below: i64,
}

impl CleanupThresholds {
    /// The settings' fractions of the model's per-move bound.
    pub fn for_model(settings: &GeneEvalConfig, model: &Model) -> CleanupThresholds {
        let bound = model.per_move_bound_ticks() as f64;
        let ticks = |fraction: f64| (fraction * bound).round() as i64;
        CleanupThresholds {
            eliminate_below: ticks(settings.eliminate_below),
            good_at_least: ticks(settings.good_at_least),
            trim_below: ticks(settings.trim_below),
        }
    }
}

/// What a clean-up did, for tests and statistics.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct CleanupReport {
    pub eliminated: usize,
    pub trimmed: usize,
    pub refilled: usize,
}

/// Score sums of one gene: over all its moves and per repetition index.
#[derive(Clone, Debug, Default)]
struct GeneScores {
    total: i64,
    moves: i64,
    per_repetition: Vec<(i64, i64)>,
}

impl GeneScores {
    fn add(&mut self, repetition: usize, score: i64) {
        self.total += score;
        self.moves += 1;
        if self.per_repetition.len() <= repetition {
            self.per_repetition.resize(repetition + 1, (0, 0));
        }
        let slot = &mut self.per_repetition[repetition];
        slot.0 += score;
        slot.1 += 1;
    }
}

/// Mean of `sum / count` below `threshold`, exactly.
fn mean_below(sum: i64, count: i64, threshold: i64) -> bool {
    (sum as i128) < threshold as i128 * count as i128
}

/// Attributes each played move of a fixed chromosome to its gene (`0..start.len()` start genes,
/// then iterative genes), with the repetition index, in the order `Expression::express_into`
/// expands them.
fn fixed_attribution(c: &FixedChromosome, moves: usize) -> Vec<Option<(usize, usize)>> {
    let mut out = Vec::with_capacity(moves);
    for (slot, gene) in c.start.iter().enumerate() {
        for rep in 0..gene.repetitions as usize {
            if out.len() == moves {
                return out;
            }
            out.push(Some((slot, rep)));
        }
    }
    let iterative_total: usize = c.iterative.iter().map(|g| g.repetitions as usize).sum();
    if iterative_total == 0 {
        out.resize(moves, None);
        return out;
    }
    while out.len() < moves {
        for (i, gene) in c.iterative.iter().enumerate() {
            for rep in 0..gene.repetitions as usize {
                if out.len() == moves {
                    return out;
                }
                out.push(Some((c.start.len() + i, rep)));
            }
        }
    }
    out
}

/// Section 4.5's clean-up of a fixed chromosome given its move scores (ticks, as `Evaluator`
/// counts them): genes whose mean move is below `eliminate_below` get 0 repetitions; genes good in
/// their first repetition (`>= good_at_least`) are cut before the first later repetition that
/// scores below `trim_below` (means over all the gene's executions); zero-repetition iterative genes
/// move to the end; random genes refill the iterative section while fewer than `min_genes` are
/// active or their repetitions sum to less than `min_repetitions`.
pub fn clean_up_fixed(
    plan: BodyPlan,
    c: &mut FixedChromosome,
    scores: &[i64],
    thresholds: CleanupThresholds,
    settings: &GeneEvalConfig,
    rng: &mut Pcg64,
) -> CleanupReport {
    let mut report = CleanupReport::default();
    let genes = c.start.len() + c.iterative.len();
    let mut per_gene = vec![GeneScores::default(); genes];
    for (attribution, &score) in fixed_attribution(c, scores.len()).iter().zip(scores) {
        if let Some((slot, rep)) = *attribution {
            per_gene[slot].add(rep, score);
        }
    }
    let start_len = c.start.len();
    for (slot, scores) in per_gene.iter().enumerate() {
        if scores.moves == 0 {
            continue;
        }
        let gene = if slot < start_len {
            &mut c.start[slot]
        } else {
            &mut c.iterative[slot - start_len]
        };
        if mean_below(scores.total, scores.moves, thresholds.eliminate_below) {
            gene.repetitions = 0;
            report.eliminated += 1;
            continue;
        }
        let (first_sum, first_count) = scores.per_repetition[0];
        if mean_below(first_sum, first_count, thresholds.good_at_least) {
            continue;
        }
        if let Some(cut) = (1..scores.per_repetition.len()).find(|&k| {
            let (sum, count) = scores.per_repetition[k];
            count > 0 && mean_below(sum, count, thresholds.trim_below)
        }) {
            gene.repetitions = cut as u8;
            report.trimmed += 1;
        }
    }
    // Move zero-repetition genes out: active genes first, in their order.
    let (active, idle): (Vec<Gene>, Vec<Gene>) =
        c.iterative.iter().partition(|g| g.repetitions > 0);
    c.iterative = active.into_iter().chain(idle).collect();
    // Refill idle slots with random genes while the thresholds are not met.
    let mut active = c.iterative.iter().filter(|g| g.repetitions > 0).count();
    let mut repetitions: u32 = c.iterative.iter().map(|g| g.repetitions as u32).sum();
    while (active < settings.min_genes || repetitions < settings.min_repetitions)
        && active < c.iterative.len()
    {
        let gene = Gene::new(
            random_activation(plan, rng),
            rng.random_range(1..=settings.refill_max_repetitions),
        );
        c.iterative[active] = gene;
        active += 1;
        repetitions += gene.repetitions as u32;
        report.refilled += 1;
    }
    report
}

/// The clean-up for variable-length chromosomes: eliminated genes are removed (an iterative section
/// keeps at least one), then random activations are appended while the iterative section is
/// shorter than `min_genes` or `min_repetitions` (every gene is one move), within the bound.
pub fn clean_up_variable(
    plan: BodyPlan,
    c: &mut VariableChromosome,
    scores: &[i64],
    thresholds: CleanupThresholds,
    settings: &GeneEvalConfig,
    bounds: &VariableConfig,
    rng: &mut Pcg64,
) -> CleanupReport {
    let mut report = CleanupReport::default();
    let mut start_scores = vec![(0i64, 0i64); c.start.len()];
    let mut iterative_scores = vec![(0i64, 0i64); c.iterative.len()];
    for (index, &score) in scores.iter().enumerate() {
        let slot = if index < c.start.len() {
            &mut start_scores[index]
        } else {
            &mut iterative_scores[(index - c.start.len()) % c.iterative.len()]
        };
        slot.0 += score;
        slot.1 += 1;
    }
    let keep = |list: &[Activation], scores: &[(i64, i64)], report: &mut CleanupReport| {
        let mut kept = Vec::with_capacity(list.len());
        for (&a, &(sum, count)) in list.iter().zip(scores) {
            if count > 0 && mean_below(sum, count, thresholds.eliminate_below) {
                report.eliminated += 1;
            } else {
                kept.push(a);
            }
        }
        kept
    };
    c.start = keep(&c.start, &start_scores, &mut report);
    let iterative = keep(&c.iterative, &iterative_scores, &mut report);
    if !iterative.is_empty() {
        c.iterative = iterative;
    } else {
        report.eliminated -= c.iterative.len().min(report.eliminated);
    }
    let wanted = settings
        .min_genes
        .max(settings.min_repetitions as usize)
        .min(bounds.max_iterative);
    while c.iterative.len() < wanted {
        c.iterative.push(random_activation(plan, rng));
        report.refilled += 1;
    }
    report
}

/// What the DFS may change.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct DfsTargets {
    pub coordinators: bool,
    pub inhibitors: bool,
    /// Improvement: task genes too (an activation bit or a repetition count).
    pub task_genes: bool,
    /// With task genes: repetitions move by one instead of having a bit flipped.
    pub repetition_step: bool,
    /// With task genes: leg shifts are among the moves.
    pub leg_shift: bool,
}

impl DfsTargets {
    pub fn control(&self) -> bool {
        self.coordinators || self.inhibitors
    }

    pub fn any(&self) -> bool {
        self.control() || self.task_genes
    }
}

/// One change the DFS tries, and how to undo it.
enum Change {
    Coordinators(u32),
    Inhibitors(u32),
    Gene(usize, Gene),
    Whole(FixedChromosome),
}

/// The inhibitor/coordinator DFS: `iterations` times, a random bit of the inhibitors or the
/// coordinators (with `task_genes`, half the time a task gene's activation bit or repetitions) is
/// changed and the changed individual kept if it is better (or, with `accept_equal`, no worse).
/// Returns the final fitness and the number of evaluations.
#[allow(clippy::too_many_arguments)]
pub fn control_dfs(
    plan: BodyPlan,
    chromosome: &mut Chromosome,
    fitness: i64,
    targets: DfsTargets,
    iterations: u32,
    accept_equal: bool,
    evaluator: &mut Evaluator,
    model: &Model,
    rng: &mut Pcg64,
) -> (i64, u32) {
    let mut fitness = fitness;
    let mut evaluations = 0;
    let Chromosome::Fixed(_) = chromosome else {
        return (fitness, 0);
    };
    if !targets.any() {
        return (fitness, 0);
    }
    for _ in 0..iterations {
        let Chromosome::Fixed(c) = chromosome else {
            unreachable!("checked above");
        };
        let genes = c.start.len() + c.iterative.len();
        let task = targets.task_genes && genes > 0 && (!targets.control() || rng.random_bool(0.5));
        let undo = if task {
            let move_kind = rng.random_range(0..if targets.leg_shift { 4 } else { 2 });
            if move_kind >= 2 {
                let before = c.clone();
                let leg = rng.random_range(0..plan.legs());
                if move_kind == 2 {
                    leg_shift(c, leg, rng.random_bool(0.5));
                } else {
                    leg_swap(plan, c, leg, rng.random_range(0..plan.legs()));
                }
                Change::Whole(before)
            } else {
                let index = rng.random_range(0..genes);
                let gene = if index < c.start.len() {
                    &mut c.start[index]
                } else {
                    &mut c.iterative[index - c.start.len()]
                };
                let old = *gene;
                if move_kind == 0 {
                    // A leg's two bits are one command (lift, pull back): change it to one of the
                    // three others, so a pushing leg can become a swinging one in one step.
                    let leg = rng.random_range(0..plan.legs());
                    let other = rng.random_range(1..4u16);
                    gene.activation = Activation(gene.activation.0 ^ (other << (2 * leg)));
                } else {
                    gene.repetitions =
                        mutate_repetitions(gene.repetitions, targets.repetition_step, rng);
                }
                Change::Gene(index, old)
            }
        } else {
            let flip_inhibitors = match (targets.coordinators, targets.inhibitors) {
                (true, true) => rng.random_bool(0.5),
                (false, true) => true,
                _ => false,
            };
            if flip_inhibitors {
                let old = c.inhibitors;
                c.inhibitors = flip_one_bit(old, inhibitor_bits(plan), rng);
                Change::Inhibitors(old)
            } else {
                let old = c.coordinators;
                c.coordinators = flip_one_bit(old, coordinator_bits(plan), rng);
                Change::Coordinators(old)
            }
        };
        let candidate = evaluator.evaluate(model, chromosome).total_ticks;
        evaluations += 1;
        if candidate > fitness || (accept_equal && candidate == fitness) {
            fitness = candidate;
            continue;
        }
        let Chromosome::Fixed(c) = chromosome else {
            unreachable!("checked above");
        };
        match undo {
            Change::Coordinators(old) => c.coordinators = old,
            Change::Inhibitors(old) => c.inhibitors = old,
            Change::Whole(old) => *c = old,
            Change::Gene(index, old) => {
                if index < c.start.len() {
                    c.start[index] = old;
                } else {
                    c.iterative[index - c.start.len()] = old;
                }
            }
        }
    }
    (fitness, evaluations)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capabilities::Capabilities;
    use crate::cga::config::CgaSettings;
    use crate::cga::convert::Expression;
    use crate::gait::{push_swing, reference};
    use crate::guard::GuardLimits;
    use crate::model::TICKS_PER_UNIT;
    use rand::SeedableRng;

    fn six() -> (Model, Evaluator) {
        let model = Model::paper(&Capabilities::defaults(BodyPlan::Six)).unwrap();
        let expression = Expression {
            plan: BodyPlan::Six,
            coordinators: true,
            inhibitors: true,
        };
        (
            model,
            Evaluator::new(expression, 100, GuardLimits::unlimited()),
        )
    }

    fn tripod_phases() -> (Activation, Activation) {
        (
            push_swing(BodyPlan::Six, &reference::TRIPOD_A),
            push_swing(BodyPlan::Six, &reference::TRIPOD_B),
        )
    }

    #[test]
    fn clean_up_trims_held_strokes_eliminates_bad_genes_and_moves_idle_genes_out() {
        let (model, mut evaluator) = six();
        let settings = CgaSettings::paper();
        let thresholds = CleanupThresholds::for_model(&settings.gene_eval, &model);
        assert_eq!(thresholds.eliminate_below, TICKS_PER_UNIT / 2);
        let (a, b) = tripod_phases();
        let lift_all = Activation(0x555);
        // A tripod whose strokes are held for 9 moves (the stroke ends after 2), with a useless
        // all-legs-up gene and an idle gene in between.
        let mut c = FixedChromosome {
            coordinators: 0,
            inhibitors: 0,
            start: smallvec::smallvec![Gene::new(a, 0)],
            iterative: smallvec::smallvec![
                Gene::new(a, 9),
                Gene::new(Activation(0), 0),
                Gene::new(lift_all, 3),
                Gene::new(b, 9),
            ],
        };
        let chromosome = Chromosome::Fixed(c.clone());
        let before = evaluator.evaluate(&model, &chromosome).total_ticks;
        let scores = evaluator.move_scores(&model, &chromosome);
        let mut rng = Pcg64::seed_from_u64(1);
        let report = clean_up_fixed(
            BodyPlan::Six,
            &mut c,
            &scores,
            thresholds,
            &settings.gene_eval,
            &mut rng,
        );
        assert_eq!(
            report,
            CleanupReport {
                eliminated: 1,
                trimmed: 2,
                refilled: 0
            }
        );
        assert_eq!(
            c.iterative.as_slice(),
            [
                Gene::new(a, 2),
                Gene::new(b, 2),
                Gene::new(Activation(0), 0),
                Gene::new(lift_all, 0),
            ]
        );
        let after = evaluator
            .evaluate(&model, &Chromosome::Fixed(c.clone()))
            .total_ticks;
        assert!(after > before);
        assert_eq!(after, 950 * TICKS_PER_UNIT);
    }

    #[test]
    fn clean_up_refills_an_emptied_iterative_section() {
        let (model, mut evaluator) = six();
        let settings = CgaSettings::paper();
        let thresholds = CleanupThresholds::for_model(&settings.gene_eval, &model);
        let mut c = FixedChromosome {
            coordinators: 0,
            inhibitors: 0,
            start: smallvec::smallvec![],
            iterative: smallvec::smallvec![
                Gene::new(Activation(0x555), 5),
                Gene::new(Activation(0), 0),
                Gene::new(Activation(0), 0),
            ],
        };
        let scores = evaluator.move_scores(&model, &Chromosome::Fixed(c.clone()));
        let mut rng = Pcg64::seed_from_u64(2);
        let report = clean_up_fixed(
            BodyPlan::Six,
            &mut c,
            &scores,
            thresholds,
            &settings.gene_eval,
            &mut rng,
        );
        assert_eq!(report.eliminated, 1);
        assert_eq!(report.refilled, 2);
        let active: Vec<&Gene> = c.iterative.iter().filter(|g| g.repetitions > 0).collect();
        assert_eq!(active.len(), 2);
        assert!(
            active
                .iter()
                .all(|g| (1..=settings.gene_eval.refill_max_repetitions).contains(&g.repetitions))
        );
        assert_eq!(c.iterative[2].repetitions, 0);
    }

    #[test]
    fn variable_clean_up_removes_bad_activations_and_refills() {
        let (model, mut evaluator) = six();
        let settings = CgaSettings::paper();
        let thresholds = CleanupThresholds::for_model(&settings.gene_eval, &model);
        let (a, b) = tripod_phases();
        let mut c = VariableChromosome {
            start: vec![Activation(0x555)],
            iterative: vec![a, a, b, b, Activation(0x555)],
        };
        let scores = evaluator.move_scores(&model, &Chromosome::Variable(c.clone()));
        let mut rng = Pcg64::seed_from_u64(3);
        let report = clean_up_variable(
            BodyPlan::Six,
            &mut c,
            &scores,
            thresholds,
            &settings.gene_eval,
            &settings.variable,
            &mut rng,
        );
        assert_eq!(report.eliminated, 2);
        assert_eq!(
            c,
            VariableChromosome {
                start: vec![],
                iterative: vec![a, a, b, b]
            }
        );
    }

    #[test]
    fn dfs_keeps_only_flips_that_do_not_hurt() {
        let (model, mut evaluator) = six();
        let (a, b) = tripod_phases();
        // The tripod with every pair inhibitor set: only legs 0.. pull back in each phase.
        let mut chromosome = Chromosome::Fixed(FixedChromosome {
            coordinators: 0,
            inhibitors: 0x7fff,
            start: smallvec::smallvec![],
            iterative: smallvec::smallvec![Gene::new(a, 2), Gene::new(b, 2)],
        });
        let start = evaluator.evaluate(&model, &chromosome).total_ticks;
        let mut rng = Pcg64::seed_from_u64(4);
        let targets = DfsTargets {
            coordinators: false,
            inhibitors: true,
            task_genes: false,
            repetition_step: false,
            leg_shift: false,
        };
        let (mut fitness, evaluations) = control_dfs(
            BodyPlan::Six,
            &mut chromosome,
            start,
            targets,
            16,
            true,
            &mut evaluator,
            &model,
            &mut rng,
        );
        assert_eq!(evaluations, 16);
        assert!(fitness >= start);
        assert_eq!(evaluator.evaluate(&model, &chromosome).total_ticks, fitness);
        for _ in 0..20 {
            fitness = control_dfs(
                BodyPlan::Six,
                &mut chromosome,
                fitness,
                targets,
                16,
                true,
                &mut evaluator,
                &model,
                &mut rng,
            )
            .0;
        }
        // The search clears the inhibitors that stop tripod legs pushing together.
        assert_eq!(fitness, 950 * TICKS_PER_UNIT);
        if let Chromosome::Fixed(f) = &chromosome {
            assert_eq!(f.coordinators, 0, "coordinators are not a target");
        }
    }
}
