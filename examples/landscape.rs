//! The six-legged landscape behind the CGA's leg-shift improvement (docs/cga.md, "Improvements"):
//! every two-gene cycle in which each leg swings, pushes or relaxes in each gene, held two moves
//! per gene, is scored; then hill climbs from random starts show how often one-leg changes alone,
//! and with leg shifts added, reach the optimum. `cargo run --release --example landscape`.

use gaitd::activation::Activation;
use gaitd::body::BodyPlan;
use gaitd::capabilities::Capabilities;
use gaitd::model::Model;

const LEGS: usize = 6;
const GENES: usize = 729; // 3^6 leg commands per gene

/// Gene `code` in base 3, leg 0 first: 0 swing (lift, forward), 1 push (down, back), 2 relax.
fn gene(code: usize) -> Activation {
    let mut word = 0u16;
    let mut rest = code;
    for leg in 0..LEGS {
        let bits = match rest % 3 {
            0 => 0b01,
            1 => 0b10,
            _ => 0b00,
        };
        word |= bits << (2 * leg);
        rest /= 3;
    }
    Activation(word)
}

fn digit(code: usize, leg: usize) -> usize {
    code / 3usize.pow(leg as u32) % 3
}

fn with_digit(code: usize, leg: usize, value: usize) -> usize {
    let place = 3usize.pow(leg as u32);
    code - digit(code, leg) * place + value * place
}

fn neighbours(a: usize, b: usize, shifts: bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for leg in 0..LEGS {
        for value in 0..3 {
            if value != digit(a, leg) {
                out.push((with_digit(a, leg, value), b));
            }
            if value != digit(b, leg) {
                out.push((a, with_digit(b, leg, value)));
            }
        }
        // With two genes, shifting a leg's commands one gene along the cycle swaps them.
        if shifts && digit(a, leg) != digit(b, leg) {
            out.push((
                with_digit(a, leg, digit(b, leg)),
                with_digit(b, leg, digit(a, leg)),
            ));
        }
    }
    out
}

fn main() {
    let model = Model::new(&Capabilities::defaults(BodyPlan::Six)).expect("default model");
    let mut fitness = vec![0i64; GENES * GENES];
    for a in 0..GENES {
        for b in 0..GENES {
            let cycle = [gene(a), gene(a), gene(b), gene(b)];
            fitness[a * GENES + b] = model.evaluate_sections(&[], &cycle, 100, 0).total_ticks;
        }
    }
    let best = *fitness.iter().max().expect("gaits");
    println!(
        "{} two-gene cycles, best {:.3} u per move",
        GENES * GENES,
        best as f64 / (100.0 * gaitd::model::TICKS_PER_UNIT as f64)
    );
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    for shifts in [false, true] {
        let trials = 2000;
        let mut reached = 0;
        for _ in 0..trials {
            let (mut a, mut b) = (next() as usize % GENES, next() as usize % GENES);
            // Random neighbour, kept when no worse: a hill climb that drifts across plateaus.
            for _ in 0..2000 {
                let options = neighbours(a, b, shifts);
                let (x, y) = options[next() as usize % options.len()];
                if fitness[x * GENES + y] >= fitness[a * GENES + b] {
                    (a, b) = (x, y);
                }
            }
            reached += usize::from(fitness[a * GENES + b] == best);
        }
        println!(
            "one-leg changes{}: {:.1} % of {trials} climbs reach the optimum",
            if shifts { " and leg shifts" } else { "" },
            100.0 * reached as f64 / trials as f64
        );
    }
}
