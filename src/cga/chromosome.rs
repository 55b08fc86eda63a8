//! The chromosome representations of section 4.1: fixed-length (global coordinators and inhibitors,
//! start and iterative genes of activation plus repetitions) and variable-length (a plain activation
//! list with the start/iterative separator), their random creation and their published records.

use crate::activation::Activation;
use crate::body::BodyPlan;
use crate::published::{ChromosomeKind, ChromosomeRecord, GeneRecord};
use rand::RngExt;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// One task of a fixed-length chromosome: an activation held for `repetitions` moves.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Gene {
    pub activation: Activation,
    pub repetitions: u8,
}

impl Gene {
    pub const fn new(activation: Activation, repetitions: u8) -> Gene {
        Gene {
            activation,
            repetitions,
        }
    }

    /// A uniformly random gene: any activation of the plan, repetitions in `0..=max_repetitions`.
    pub fn random(plan: BodyPlan, max_repetitions: u8, rng: &mut Pcg64) -> Gene {
        Gene {
            activation: random_activation(plan, rng),
            repetitions: rng.random_range(0..=max_repetitions),
        }
    }
}

pub fn random_activation(plan: BodyPlan, rng: &mut Pcg64) -> Activation {
    Activation(rng.random::<u16>() & plan.activation_mask())
}

/// Bits of the coordinators word: six legs two per leg (back-down, forward-up), eight legs four.
pub const fn coordinator_bits(plan: BodyPlan) -> u32 {
    match plan {
        BodyPlan::Six => 12,
        BodyPlan::Eight => 32,
    }
}

/// Bits of the inhibitors word: six legs one per pair of legs (15), eight legs one per leg.
pub const fn inhibitor_bits(plan: BodyPlan) -> u32 {
    match plan {
        BodyPlan::Six => 15,
        BodyPlan::Eight => 8,
    }
}

/// The mask of a word `bits` wide.
pub const fn width_mask(bits: u32) -> u32 {
    if bits >= 32 {
        u32::MAX
    } else {
        (1u32 << bits) - 1
    }
}

/// Section 4.1's fixed-length chromosome.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct FixedChromosome {
    pub coordinators: u32,
    pub inhibitors: u32,
    pub start: Vec<Gene>,
    pub iterative: Vec<Gene>,
}

impl FixedChromosome {
    /// "All sections of the starting chromosomes were initialized with a random number within the
    /// appropriate range" (section 1).
    pub fn random(
        plan: BodyPlan,
        start_genes: usize,
        iterative_genes: usize,
        max_repetitions: u8,
        rng: &mut Pcg64,
    ) -> FixedChromosome {
        let coordinators = rng.random::<u32>() & width_mask(coordinator_bits(plan));
        let inhibitors = rng.random::<u32>() & width_mask(inhibitor_bits(plan));
        let start = (0..start_genes)
            .map(|_| Gene::random(plan, max_repetitions, rng))
            .collect();
        let iterative = (0..iterative_genes)
            .map(|_| Gene::random(plan, max_repetitions, rng))
            .collect();
        FixedChromosome {
            coordinators,
            inhibitors,
            start,
            iterative,
        }
    }
}

/// Figure 10's variable-length chromosome: every gene is one activation.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct VariableChromosome {
    pub start: Vec<Activation>,
    pub iterative: Vec<Activation>,
}

impl VariableChromosome {
    pub fn random(
        plan: BodyPlan,
        start_max: usize,
        iterative_max: usize,
        rng: &mut Pcg64,
    ) -> VariableChromosome {
        let start_len = rng.random_range(0..=start_max);
        let iterative_len = rng.random_range(1..=iterative_max.max(1));
        VariableChromosome {
            start: (0..start_len)
                .map(|_| random_activation(plan, rng))
                .collect(),
            iterative: (0..iterative_len)
                .map(|_| random_activation(plan, rng))
                .collect(),
        }
    }
}

/// Either representation; a population holds one kind only.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Chromosome {
    Fixed(FixedChromosome),
    Variable(VariableChromosome),
}

impl Chromosome {
    pub fn record(&self) -> ChromosomeRecord {
        match self {
            Chromosome::Fixed(c) => ChromosomeRecord {
                kind: ChromosomeKind::Fixed,
                coordinators: c.coordinators,
                inhibitors: c.inhibitors,
                start: c.start.iter().map(|&g| g.into()).collect(),
                iterative: c.iterative.iter().map(|&g| g.into()).collect(),
            },
            Chromosome::Variable(c) => {
                let genes = |list: &[Activation]| -> Vec<GeneRecord> {
                    list.iter()
                        .map(|&activation| GeneRecord {
                            activation,
                            repetitions: 1,
                        })
                        .collect()
                };
                ChromosomeRecord {
                    kind: ChromosomeKind::Variable,
                    coordinators: 0,
                    inhibitors: 0,
                    start: genes(&c.start),
                    iterative: genes(&c.iterative),
                }
            }
        }
    }

    /// Rebuilds a chromosome from its record (a checkpoint or a published gait), refusing values
    /// a chromosome of this plan cannot hold.
    pub fn from_record(plan: BodyPlan, record: &ChromosomeRecord) -> Result<Chromosome, String> {
        let check = |genes: &[GeneRecord]| -> Result<(), String> {
            for gene in genes {
                Activation::from_word(plan, gene.activation.0 as u32).map_err(|e| e.to_string())?;
            }
            Ok(())
        };
        check(&record.start)?;
        check(&record.iterative)?;
        match record.kind {
            ChromosomeKind::Fixed => {
                for (name, value, bits) in [
                    ("coordinators", record.coordinators, coordinator_bits(plan)),
                    ("inhibitors", record.inhibitors, inhibitor_bits(plan)),
                ] {
                    if value & !width_mask(bits) != 0 {
                        return Err(format!(
                            "{name} {value:#x} set bits beyond the {bits} of a {}-legged chromosome",
                            plan.legs()
                        ));
                    }
                }
                Ok(Chromosome::Fixed(FixedChromosome {
                    coordinators: record.coordinators,
                    inhibitors: record.inhibitors,
                    start: record.start.iter().map(|&g| g.into()).collect(),
                    iterative: record.iterative.iter().map(|&g| g.into()).collect(),
                }))
            }
            ChromosomeKind::Variable => {
                if record
                    .start
                    .iter()
                    .chain(&record.iterative)
                    .any(|g| g.repetitions != 1)
                {
                    return Err("variable-length genes have exactly one repetition".into());
                }
                Ok(Chromosome::Variable(VariableChromosome {
                    start: record.start.iter().map(|g| g.activation).collect(),
                    iterative: record.iterative.iter().map(|g| g.activation).collect(),
                }))
            }
        }
    }
}

impl From<Gene> for GeneRecord {
    fn from(gene: Gene) -> GeneRecord {
        GeneRecord {
            activation: gene.activation,
            repetitions: gene.repetitions,
        }
    }
}

impl From<GeneRecord> for Gene {
    fn from(record: GeneRecord) -> Gene {
        Gene {
            activation: record.activation,
            repetitions: record.repetitions,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn random_chromosomes_respect_their_widths() {
        let mut rng = Pcg64::seed_from_u64(7);
        for plan in BodyPlan::ALL {
            for _ in 0..200 {
                let c = FixedChromosome::random(plan, 1, 12, 255, &mut rng);
                assert_eq!(c.coordinators & !width_mask(coordinator_bits(plan)), 0);
                assert_eq!(c.inhibitors & !width_mask(inhibitor_bits(plan)), 0);
                assert_eq!((c.start.len(), c.iterative.len()), (1, 12));
                assert!(
                    c.start
                        .iter()
                        .chain(&c.iterative)
                        .all(|g| g.activation.0 & !plan.activation_mask() == 0)
                );
            }
        }
    }

    #[test]
    fn records_round_trip() {
        let mut rng = Pcg64::seed_from_u64(8);
        let fixed = Chromosome::Fixed(FixedChromosome::random(
            BodyPlan::Eight,
            1,
            12,
            255,
            &mut rng,
        ));
        let variable =
            Chromosome::Variable(VariableChromosome::random(BodyPlan::Six, 4, 16, &mut rng));
        assert_eq!(
            Chromosome::from_record(BodyPlan::Eight, &fixed.record()).unwrap(),
            fixed
        );
        assert_eq!(
            Chromosome::from_record(BodyPlan::Six, &variable.record()).unwrap(),
            variable
        );
        let mut bad = fixed.record();
        bad.inhibitors = 0x100;
        assert!(Chromosome::from_record(BodyPlan::Eight, &bad).is_err());
    }
}
