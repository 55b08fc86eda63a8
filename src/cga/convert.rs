//! Chromosome conversion (section 4.3): coordinators and inhibitors applied to each gene's activation,
//! repetitions expanded, giving the primitive start/iterative lists the model and the robot run.
//!
//! Six legs: pair inhibitors, then coordinators, both here. Eight legs: coordinators here; the
//! neighbour inhibitors need the current stance, so they travel with the lists to the model
//! (`Model::evaluate_sections`) and are baked in (`Model::bake_inhibitors`) only for the gait the
//! robot plays. docs/cga.md gives the bit orders.

use super::chromosome::{Chromosome, FixedChromosome, Gene, coordinator_bits, width_mask};
use crate::activation::Activation;
use crate::body::BodyPlan;
use crate::gait::{Gait, GaitError};
use crate::guard::GuardLimits;
use crate::model::Model;

/// Bits 0, 2, 4, ...: one per leg at its vertical actuator's position.
const EVEN_BITS: u16 = 0x5555;

/// Coordinators as masks over legs, each bit at the leg's vertical-actuator position (bit `2k`).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct CoordinatorMasks {
    /// Lifting forces the leg forward (six legs: "forward-up").
    pub up_forward: u16,
    /// Lifting forces the leg back.
    pub up_back: u16,
    /// Pulling back forces the leg down.
    pub back_down: u16,
    /// Not pulling back (returning forward) forces the leg down.
    pub forward_down: u16,
}

impl CoordinatorMasks {
    /// Decodes a coordinators word. Six legs: bit `2k` is leg `k`'s back-down coordinator, bit
    /// `2k + 1` its forward-up coordinator. Eight legs: leg `k`'s nibble at bits `4k..4k+4`: bit 0
    /// a horizontal coordinator exists, bit 1 which (0 back-down, 1 forward-down), bit 2 a vertical
    /// coordinator exists, bit 3 which (0 up-forward, 1 up-back).
    pub fn decode(plan: BodyPlan, word: u32) -> CoordinatorMasks {
        let word = word & width_mask(coordinator_bits(plan));
        match plan {
            BodyPlan::Six => CoordinatorMasks {
                up_forward: (word >> 1) as u16 & EVEN_BITS & plan.activation_mask(),
                up_back: 0,
                back_down: word as u16 & EVEN_BITS & plan.activation_mask(),
                forward_down: 0,
            },
            BodyPlan::Eight => {
                let mut masks = CoordinatorMasks::default();
                for leg in 0..8 {
                    let nibble = word >> (4 * leg) & 0xf;
                    let bit = 1u16 << (2 * leg);
                    if nibble & 0b0001 != 0 {
                        if nibble & 0b0010 == 0 {
                            masks.back_down |= bit;
                        } else {
                            masks.forward_down |= bit;
                        }
                    }
                    if nibble & 0b0100 != 0 {
                        if nibble & 0b1000 == 0 {
                            masks.up_forward |= bit;
                        } else {
                            masks.up_back |= bit;
                        }
                    }
                }
                masks
            }
        }
    }

    /// Applies the coordinators to one activation: first the vertical (up-triggered) coordinator
    /// sets the horizontal bit of a lifting leg, then the horizontal coordinator lowers the leg if
    /// its horizontal bit (after the first step) triggers it. In this order the result satisfies
    /// both of a leg's coordinators at once, for every combination (tested exhaustively).
    #[inline]
    pub fn apply(&self, activation: Activation) -> Activation {
        let word = activation.0;
        let mut up = word & EVEN_BITS;
        let mut back = (word >> 1) & EVEN_BITS;
        back = (back & !(up & self.up_forward)) | (up & self.up_back);
        up &= !((back & self.back_down) | (!back & EVEN_BITS & self.forward_down));
        Activation(up | back << 1)
    }
}

/// Position of the six-legged pair inhibitor between legs `first < second`: groups of 5, 4, 3, 2, 1
/// bits for legs 0 to 4, each listing the later legs in order.
pub const fn pair_inhibitor_bit(first: usize, second: usize) -> u32 {
    let group_start = 5 * first - first * (first.saturating_sub(1)) / 2;
    (group_start + (second - first - 1)) as u32
}

/// Six legs: a set pair inhibitor stops the pair pulling back at once; the lower-numbered leg keeps
/// its stroke and the other's horizontal bit is cleared. Legs are taken in order, each against the
/// legs still pulling back after the earlier pairs, so an inhibited leg inhibits nobody.
#[inline]
pub fn apply_pair_inhibitors(activation: Activation, inhibitors: u32) -> Activation {
    PairInhibitors::decode(inhibitors).apply(activation)
}

/// The six-legged pair inhibitors as, per leg, the pull-back bits it stops when it pulls back.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct PairInhibitors {
    stops: [u16; 5],
}

impl PairInhibitors {
    pub fn decode(inhibitors: u32) -> PairInhibitors {
        let mut stops = [0u16; 5];
        for (first, stop) in stops.iter_mut().enumerate() {
            for second in first + 1..6 {
                if inhibitors >> pair_inhibitor_bit(first, second) & 1 == 1 {
                    *stop |= 1 << (2 * second + 1);
                }
            }
        }
        PairInhibitors { stops }
    }

    #[inline]
    pub fn apply(&self, activation: Activation) -> Activation {
        let mut word = activation.0;
        for (first, &stop) in self.stops.iter().enumerate() {
            if word >> (2 * first + 1) & 1 == 1 {
                word &= !stop;
            }
        }
        Activation(word)
    }
}

/// The control genes that act during conversion, decoded once per chromosome.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct ControlGenes {
    pub coordinators: CoordinatorMasks,
    /// Six legs' pair inhibitors, when any is set and they are switched on.
    pub pairs: Option<PairInhibitors>,
}

/// Which of a chromosome's control genes take effect (the ablation switches).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Expression {
    pub plan: BodyPlan,
    pub coordinators: bool,
    pub inhibitors: bool,
}

/// A chromosome in primitive form: activation lists with repetitions expanded, and the neighbour
/// inhibitors (leg mask) the model must apply during movement (eight legs; 0 for six).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Phenotype {
    pub start: Vec<Activation>,
    pub iterative: Vec<Activation>,
    pub neighbour_inhibitors: u16,
}

impl Expression {
    /// The activation a fixed-length gene contributes after its control genes (section 4.3).
    #[inline]
    pub fn gene_activation(&self, control: &ControlGenes, gene: Gene) -> Activation {
        let mut activation = gene.activation;
        if let Some(pairs) = &control.pairs {
            activation = pairs.apply(activation);
        }
        if self.coordinators {
            activation = control.coordinators.apply(activation);
        }
        activation
    }

    /// A chromosome's control genes decoded, as far as they take effect.
    pub fn control_genes(&self, chromosome: &FixedChromosome) -> ControlGenes {
        ControlGenes {
            coordinators: if self.coordinators {
                CoordinatorMasks::decode(self.plan, chromosome.coordinators)
            } else {
                CoordinatorMasks::default()
            },
            pairs: (self.plan == BodyPlan::Six && self.inhibitors && chromosome.inhibitors != 0)
                .then(|| PairInhibitors::decode(chromosome.inhibitors)),
        }
    }

    pub fn neighbour_inhibitors(&self, chromosome: &Chromosome) -> u16 {
        match chromosome {
            Chromosome::Fixed(c) if self.plan == BodyPlan::Eight && self.inhibitors => {
                (c.inhibitors & 0xff) as u16
            }
            _ => 0,
        }
    }

    /// The converted gene listing: each gene's new activation with its repetitions (the step of
    /// section 4.3 before the repetitions are applied).
    pub fn gene_listing(&self, chromosome: &FixedChromosome) -> (Vec<Gene>, Vec<Gene>) {
        let control = self.control_genes(chromosome);
        let convert = |genes: &[Gene]| -> Vec<Gene> {
            genes
                .iter()
                .map(|&g| Gene::new(self.gene_activation(&control, g), g.repetitions))
                .collect()
        };
        (convert(&chromosome.start), convert(&chromosome.iterative))
    }

    /// Writes the primitive form into `out`. With `limit`, the lists are cut once `limit`
    /// activations have been written, which changes nothing an evaluation of `limit` moves sees.
    /// An iterative section with no activations (every repetition 0) becomes one relax-all: the
    /// controller holds its actuators relaxed.
    pub fn express_into(&self, chromosome: &Chromosome, limit: Option<usize>, out: &mut Phenotype) {
        let limit = limit.unwrap_or(usize::MAX);
        out.start.clear();
        out.iterative.clear();
        out.neighbour_inhibitors = self.neighbour_inhibitors(chromosome);
        match chromosome {
            Chromosome::Fixed(c) => {
                let control = self.control_genes(c);
                let mut written = 0usize;
                for &gene in &c.start {
                    let n = (gene.repetitions as usize).min(limit - written);
                    let a = self.gene_activation(&control, gene);
                    out.start.extend(std::iter::repeat_n(a, n));
                    written += n;
                }
                for &gene in &c.iterative {
                    let n = (gene.repetitions as usize).min(limit.saturating_sub(written));
                    if n == 0 && gene.repetitions > 0 {
                        break;
                    }
                    let a = self.gene_activation(&control, gene);
                    out.iterative.extend(std::iter::repeat_n(a, n));
                    written += n;
                }
            }
            Chromosome::Variable(c) => {
                let head = c.start.len().min(limit);
                out.start.extend_from_slice(&c.start[..head]);
                let tail = c.iterative.len().min(limit - head);
                out.iterative.extend_from_slice(&c.iterative[..tail]);
            }
        }
        if out.iterative.is_empty() {
            out.iterative.push(Activation::RELAX_ALL);
        }
    }

    pub fn express(&self, chromosome: &Chromosome) -> Phenotype {
        let mut out = Phenotype::default();
        self.express_into(chromosome, None, &mut out);
        out
    }

    /// The gait the robot plays: the primitive form, with eight-legged neighbour inhibitors baked
    /// in so that a primitive controller behaves as the model did (`fitness::bake_guarded`: as
    /// `Model::bake_inhibitors`, with the guard's relaxations, which change what the inhibitors
    /// see, played along). Fails when the result does not fit a controller's list.
    pub fn primitive_gait(
        &self,
        model: &Model,
        chromosome: &Chromosome,
        limits: &GuardLimits,
    ) -> Result<Gait, GaitError> {
        let phenotype = self.express(chromosome);
        if phenotype.neighbour_inhibitors == 0 {
            return Gait::new(self.plan, phenotype.start, phenotype.iterative);
        }
        let (start, iterative) = super::fitness::bake_guarded(
            model,
            &phenotype.start,
            &phenotype.iterative,
            phenotype.neighbour_inhibitors,
            limits,
        )?;
        Gait::new(self.plan, start, iterative)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capabilities::Capabilities;
    use crate::cga::chromosome::{VariableChromosome, inhibitor_bits};
    use proptest::prelude::*;

    fn legs(plan: BodyPlan, word: u16) -> Vec<(bool, bool)> {
        let a = Activation(word);
        (0..plan.legs())
            .map(|l| (a.lifts(l), a.pulls_back(l)))
            .collect()
    }

    #[test]
    fn six_legged_coordinators_force_back_legs_down_and_up_legs_forward() {
        // Leg 0 back-down (bit 0), leg 1 forward-up (bit 3).
        let masks = CoordinatorMasks::decode(BodyPlan::Six, 0b1001);
        // Leg 0 lifts and pulls back: it is pulled down. Leg 1 lifts and pulls back: sent forward.
        let a = Activation::from_legs(&[(true, true), (true, true), (true, true)]);
        let out = masks.apply(a);
        assert_eq!(
            legs(BodyPlan::Six, out.0)[..3],
            [(false, true), (true, false), (true, true)]
        );
        // Without their trigger the coordinators do nothing.
        let idle = Activation::from_legs(&[(true, false), (false, true)]);
        assert_eq!(masks.apply(idle), idle);
    }

    #[test]
    fn eight_legged_coordinator_nibbles_decode_in_the_documented_order() {
        // Leg 0: back-down (0b0001); leg 1: forward-down (0b0011); leg 2: up-forward (0b0100);
        // leg 3: up-back (0b1100).
        let word = 0b0001 | 0b0011 << 4 | 0b0100 << 8 | 0b1100 << 12;
        let masks = CoordinatorMasks::decode(BodyPlan::Eight, word);
        assert_eq!(
            masks,
            CoordinatorMasks {
                back_down: 1,
                forward_down: 1 << 2,
                up_forward: 1 << 4,
                up_back: 1 << 6,
            }
        );
        let a = Activation::from_legs(&[(true, true), (true, false), (true, true), (true, false)]);
        assert_eq!(
            legs(BodyPlan::Eight, masks.apply(a).0)[..4],
            [(false, true), (false, false), (true, false), (true, true)]
        );
    }

    #[test]
    fn coordinators_always_leave_an_activation_that_obeys_them() {
        for nibble in 0u32..16 {
            let masks = CoordinatorMasks::decode(BodyPlan::Eight, nibble);
            for word in 0u16..4 {
                let out = masks.apply(Activation(word));
                let (up, back) = (out.lifts(0), out.pulls_back(0));
                let has = |m: u16| m & 1 == 1;
                assert!(
                    !(has(masks.back_down) && back && up),
                    "{nibble:04b} {word:02b}"
                );
                assert!(!(has(masks.forward_down) && !back && up));
                assert!(!(has(masks.up_forward) && up && back));
                assert!(!(has(masks.up_back) && up && !back));
            }
        }
    }

    #[test]
    fn pair_inhibitor_bits_follow_the_papers_groups() {
        assert_eq!(pair_inhibitor_bit(0, 1), 0);
        assert_eq!(pair_inhibitor_bit(0, 5), 4);
        assert_eq!(pair_inhibitor_bit(1, 2), 5);
        assert_eq!(pair_inhibitor_bit(2, 3), 9);
        assert_eq!(pair_inhibitor_bit(3, 4), 12);
        assert_eq!(pair_inhibitor_bit(4, 5), 14);
        let mut seen = 0u32;
        for a in 0..6 {
            for b in a + 1..6 {
                seen |= 1 << pair_inhibitor_bit(a, b);
            }
        }
        assert_eq!(seen, width_mask(inhibitor_bits(BodyPlan::Six)));
    }

    #[test]
    fn pair_inhibitor_lets_the_first_leg_move_back_and_stops_the_second() {
        let all_back = Activation::from_legs(&[(false, true); 6]);
        let two_three = 1 << pair_inhibitor_bit(2, 3);
        let out = apply_pair_inhibitors(all_back, two_three);
        assert!(out.pulls_back(2) && !out.pulls_back(3));
        // An inhibited leg does not go on to inhibit: 2 stops 3, so 3's inhibitor on 4 is idle.
        let chain = two_three | 1 << pair_inhibitor_bit(3, 4);
        let out = apply_pair_inhibitors(all_back, chain);
        assert!(out.pulls_back(2) && !out.pulls_back(3) && out.pulls_back(4));
        // Only pulling back is inhibited.
        let lifts = Activation::from_legs(&[(true, false); 6]);
        assert_eq!(apply_pair_inhibitors(lifts, 0x7fff), lifts);
    }

    #[test]
    fn conversion_applies_inhibitors_before_coordinators_and_expands_repetitions() {
        let expression = Expression {
            plan: BodyPlan::Six,
            coordinators: true,
            inhibitors: true,
        };
        // Legs 0 and 1 lift and pull back; inhibitor (0, 1) clears leg 1's pull; leg 1's back-down
        // coordinator (bit 2) then has nothing to act on, while leg 0's (bit 0) pulls it down.
        let a = Activation::from_legs(&[(true, true), (true, true)]);
        let chromosome = Chromosome::Fixed(FixedChromosome {
            coordinators: 0b0101,
            inhibitors: 1 << pair_inhibitor_bit(0, 1),
            start: smallvec::smallvec![Gene::new(a, 2)],
            iterative: smallvec::smallvec![Gene::new(a, 0), Gene::new(Activation(0), 3)],
        });
        let p = expression.express(&chromosome);
        let converted = Activation::from_legs(&[(false, true), (true, false)]);
        assert_eq!(p.start, vec![converted, converted]);
        assert_eq!(p.iterative, vec![Activation(0); 3]);
        assert_eq!(p.neighbour_inhibitors, 0);
        // Switched off, neither acts.
        let bare = Expression {
            coordinators: false,
            inhibitors: false,
            ..expression
        };
        assert_eq!(bare.express(&chromosome).start, vec![a, a]);
    }

    #[test]
    fn eight_legged_inhibitors_go_to_the_model_and_are_baked_for_the_robot() {
        let model = Model::paper(&Capabilities::defaults(BodyPlan::Eight)).unwrap();
        let expression = Expression {
            plan: BodyPlan::Eight,
            coordinators: false,
            inhibitors: true,
        };
        let lift_all = Activation(0x5555);
        let chromosome = Chromosome::Fixed(FixedChromosome {
            coordinators: 0,
            inhibitors: 0b1,
            start: smallvec::smallvec![],
            iterative: smallvec::smallvec![Gene::new(lift_all, 1), Gene::new(Activation(0), 1)],
        });
        let p = expression.express(&chromosome);
        assert_eq!(p.iterative, vec![lift_all, Activation(0)]);
        assert_eq!(p.neighbour_inhibitors, 1);
        let gait = expression
            .primitive_gait(&model, &chromosome, &GuardLimits::default())
            .unwrap();
        assert_eq!(
            model.evaluate_sections(gait.start(), gait.iterative(), 100, 0),
            model.evaluate_sections(&p.start, &p.iterative, 100, 1)
        );
    }

    #[test]
    fn an_empty_iterative_section_holds_relax_all() {
        let expression = Expression {
            plan: BodyPlan::Six,
            coordinators: true,
            inhibitors: true,
        };
        let chromosome = Chromosome::Fixed(FixedChromosome {
            coordinators: 0,
            inhibitors: 0,
            start: smallvec::smallvec![Gene::new(Activation(1), 1)],
            iterative: smallvec::smallvec![Gene::new(Activation(2), 0)],
        });
        assert_eq!(
            expression.express(&chromosome).iterative,
            vec![Activation::RELAX_ALL]
        );
    }

    fn arb_fixed(plan: BodyPlan) -> impl Strategy<Value = FixedChromosome> {
        let gene = (0..=plan.activation_mask(), any::<u8>())
            .prop_map(|(a, r)| Gene::new(Activation(a), r));
        (
            any::<u32>(),
            any::<u32>(),
            proptest::collection::vec(gene.clone(), 0..3),
            proptest::collection::vec(gene, 1..14),
        )
            .prop_map(move |(c, i, start, iterative)| FixedChromosome {
                coordinators: c & width_mask(coordinator_bits(plan)),
                inhibitors: i & width_mask(inhibitor_bits(plan)),
                start: start.into(),
                iterative: iterative.into(),
            })
    }

    proptest! {
        #[test]
        fn expansion_lengths_and_truncation_agree(
            plan in prop_oneof![Just(BodyPlan::Six), Just(BodyPlan::Eight)],
            seed in any::<u64>(),
            limit in 1usize..300,
            coordinators in any::<bool>(),
            inhibitors in any::<bool>(),
        ) {
            use rand::SeedableRng;
            let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
            let fixed = FixedChromosome::random(plan, 1 + (seed % 2) as usize, 12, 255, &mut rng);
            let expression = Expression { plan, coordinators, inhibitors };
            let chromosome = Chromosome::Fixed(fixed.clone());
            let full = expression.express(&chromosome);
            let start_len: usize = fixed.start.iter().map(|g| g.repetitions as usize).sum();
            let iter_len: usize = fixed.iterative.iter().map(|g| g.repetitions as usize).sum();
            prop_assert_eq!(full.start.len(), start_len);
            prop_assert_eq!(full.iterative.len(), iter_len.max(1));
            // Every activation stays within the plan's bits.
            for a in full.start.iter().chain(&full.iterative) {
                prop_assert_eq!(a.0 & !plan.activation_mask(), 0);
            }
            // The truncated form is a prefix of the full one and plays the same first moves.
            let mut cut = Phenotype::default();
            expression.express_into(&chromosome, Some(limit), &mut cut);
            let played = |p: &Phenotype| -> Vec<Activation> {
                p.start.iter().chain(p.iterative.iter().cycle()).take(limit).copied().collect()
            };
            prop_assert_eq!(played(&cut), played(&full));
            prop_assert!(cut.start.len() + cut.iterative.len() <= limit.max(1) + 1);
            // The gene listing expands to the same lists.
            let (start_genes, iter_genes) = expression.gene_listing(&fixed);
            let expand = |genes: &[Gene]| -> Vec<Activation> {
                genes.iter().flat_map(|g| std::iter::repeat_n(g.activation, g.repetitions as usize)).collect()
            };
            prop_assert_eq!(expand(&start_genes), full.start.clone());
            if iter_len > 0 {
                prop_assert_eq!(expand(&iter_genes), full.iterative.clone());
            }
        }

        #[test]
        fn six_legged_conversion_never_pulls_an_inhibited_pair_back_together(
            fixed in arb_fixed(BodyPlan::Six),
        ) {
            let expression = Expression { plan: BodyPlan::Six, coordinators: false, inhibitors: true };
            let (start, iterative) = expression.gene_listing(&fixed);
            for gene in start.iter().chain(&iterative) {
                for a in 0..6 {
                    for b in a + 1..6 {
                        if fixed.inhibitors >> pair_inhibitor_bit(a, b) & 1 == 1 {
                            prop_assert!(!(gene.activation.pulls_back(a) && gene.activation.pulls_back(b)));
                        }
                    }
                }
            }
        }

        #[test]
        fn variable_length_conversion_is_the_list_itself(seed in any::<u64>()) {
            use rand::SeedableRng;
            let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
            let v = VariableChromosome::random(BodyPlan::Six, 4, 16, &mut rng);
            let expression = Expression { plan: BodyPlan::Six, coordinators: true, inhibitors: true };
            let p = expression.express(&Chromosome::Variable(v.clone()));
            prop_assert_eq!(p.start, v.start);
            prop_assert_eq!(p.iterative, v.iterative);
        }
    }
}
