//! Checks `gaitd evaluate` against tests/reference_model/model.py, a Python reimplementation written from docs/model.md alone.
//!
//! If the two disagree, either the page or the code is wrong: the page claims to be enough to
//! reproduce every fitness to the last printed digit.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

const PYTHON_MODEL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/reference_model/model.py"
);

/// xorshift64*: a fixed, dependency-free generator so the cases are the same on every run.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, bound: u64) -> u64 {
        self.next() % bound
    }

    /// A word whose bits are 1 with probability `per_mille / 1000`.
    fn word(&mut self, bits: u32, per_mille: u64) -> u32 {
        (0..bits)
            .filter(|_| self.below(1000) < per_mille)
            .map(|bit| 1 << bit)
            .sum()
    }
}

/// Figure 4 text of one gait; character `i` of a line is bit `i` of the activation word.
fn figure4(bits: u32, start: &[u32], iterative: &[u32]) -> String {
    let line = |word: &u32| {
        (0..bits)
            .map(|bit| if word >> bit & 1 == 1 { "1" } else { "0" })
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mut text = String::new();
    for word in start {
        text += &line(word);
        text += "\n";
    }
    text += "-1\n";
    for word in iterative {
        text += &line(word);
        text += "\n";
    }
    text
}

/// Word from the paper's string form (character `i` = bit `i`).
fn word(text: &str) -> u32 {
    text.chars()
        .enumerate()
        .filter(|(_, c)| *c == '1')
        .map(|(bit, _)| 1 << bit)
        .sum()
}

fn gaits(legs: u32, seed: u64, random_count: usize) -> Vec<String> {
    let bits = 2 * legs;
    let all_ones = (1u32 << bits) - 1;
    let mut gaits = Vec::new();
    if legs == 6 {
        let (a, b) = (word("100101101001"), word("011010010110"));
        gaits.push(figure4(bits, &[], &[a, a, b, b]));
        gaits.push(figure4(bits, &[], &[a, b]));
        gaits.push(figure4(bits, &[a, a, a], &[b]));
    } else {
        let (a, b) = (word("0110100101101001"), word("1001011010010110"));
        gaits.push(figure4(bits, &[], &[a, a, b, b]));
        gaits.push(figure4(bits, &[], &[a, b]));
        gaits.push(figure4(bits, &[b], &[a, a, a, b]));
    }
    gaits.push(figure4(bits, &[], &[0]));
    gaits.push(figure4(bits, &[], &[all_ones]));
    gaits.push(figure4(bits, &[all_ones, all_ones], &[0]));
    gaits.push(figure4(bits, &[0], &[all_ones, 0]));
    // Only the horizontal bits, only the vertical bits.
    let horizontal: u32 = (0..legs).map(|leg| 1 << (2 * leg + 1)).sum();
    gaits.push(figure4(bits, &[], &[horizontal, 0]));
    gaits.push(figure4(bits, &[], &[all_ones ^ horizontal, horizontal]));

    let mut rng = XorShift(seed);
    for _ in 0..random_count {
        // Vary the density so that stances from "all down" to "all up" all occur.
        let per_mille = [150, 300, 500, 700, 850][rng.below(5) as usize];
        let start: Vec<u32> = (0..rng.below(4))
            .map(|_| rng.word(bits, per_mille))
            .collect();
        let iterative: Vec<u32> = (0..1 + rng.below(12))
            .map(|_| rng.word(bits, per_mille))
            .collect();
        gaits.push(figure4(bits, &start, &iterative));
    }
    gaits
}

/// Capability files (None = the binary's embedded defaults), each evaluated over some number of moves.
fn capability_groups(legs: u32) -> Vec<(Option<String>, u32)> {
    let last = legs - 1;
    vec![
        (None, 100),
        (None, 2),
        (
            Some(format!(
                "legs = {legs}\n[all]\nmax_up = 10\nmax_down = 0\nmax_back = 20\n"
            )),
            37,
        ),
        // One leg disabled: lowered as far as it goes it is still in the air.
        (
            Some(format!(
                "legs = {legs}\n[leg.3]\nmax_down = 10\nmax_up = 10\n"
            )),
            100,
        ),
        // Fractional lengths and rates, with quanta that do not divide evenly.
        (
            Some(format!(
                "legs = {legs}\n[all]\nmax_back = 3.5\nhorizontal_rate = 1.2\n"
            )),
            100,
        ),
        (
            Some(format!(
                "legs = {legs}\n[all]\nmax_back = 7.25\nhorizontal_rate = 2.1\n\
                 [leg.0]\nhorizontal_rate = 3.3\n[leg.{last}]\nmax_back = 5.0005\nhorizontal_rate = 1.0005\n"
            )),
            100,
        ),
        // Different vertical rates and heights: partial lifts, feet below the ground line.
        (
            Some(format!(
                "legs = {legs}\n[all]\nvertical_rate = 4\nmax_down = -2\n\
                 [leg.1]\nvertical_rate = 3.3\nmax_up = 7\n[leg.2]\nvertical_rate = 12.5\n\
                 [leg.4]\nmax_up = 2.5\nvertical_rate = 1.25\nmax_down = -1.25\nhorizontal_rate = 6\n"
            )),
            100,
        ),
        (
            Some(format!(
                "legs = {legs}\n[all]\nvertical_rate = 0.7\nmax_up = 1.4\nmax_down = -0.7\n\
                 horizontal_rate = 4.5\nmax_back = 9\n[leg.5]\nmax_down = 0.5\nmax_up = 1\n"
            )),
            100,
        ),
        // Model version 2's lift times: quick, slow (handover at the end of the move), fractional
        // thousandths that round, and an old file without the field (the default, one move).
        (
            Some(format!(
                "legs = {legs}\n[all]\nlift_time = 0.25\n[leg.1]\nlift_time = 2.5\n\
                 [leg.2]\nlift_time = 0.3335\nhorizontal_rate = 7.7\n[leg.3]\nlift_time = 0\n"
            )),
            100,
        ),
        (
            Some(format!(
                "legs = {legs}\n[all]\nlift_time = 0.7\nvertical_rate = 5\nhorizontal_rate = 3.3\n\
                 max_back = 9.9\n[leg.0]\nlift_time = 1.999\n"
            )),
            100,
        ),
    ]
}

struct Case {
    gait: PathBuf,
    capabilities: Option<PathBuf>,
    moves: u32,
    /// `gaitd evaluate --stability` (docs/model.md, "The eight-legged optimum").
    stability: &'static str,
    /// `gaitd evaluate --model`: `v2`, `v3`, `v4`, `v5`, `v6` or `paper`.
    model: &'static str,
}

/// What one evaluation reports: the fitness, the exact total it is taken of (`"ticks"`, docs/model.md
/// section 7) and the turning push (`"turn"`, u).
#[derive(Clone, Copy)]
struct Outcome {
    fitness: f64,
    ticks: i64,
    turn: f64,
}

impl Outcome {
    fn of(json: &serde_json::Value, who: &str) -> Outcome {
        Outcome {
            fitness: json["fitness"]
                .as_f64()
                .unwrap_or_else(|| panic!("a numeric \"fitness\" field from {who}")),
            ticks: json["ticks"]
                .as_i64()
                .unwrap_or_else(|| panic!("an integer \"ticks\" field from {who}")),
            turn: json["turn"]
                .as_f64()
                .unwrap_or_else(|| panic!("a numeric \"turn\" field from {who}")),
        }
    }

    /// Version 6's turn in whole ticks (it is ticks over 840000000, docs/model.md section 17):
    /// immune to a last-place difference in how the JSON double was printed or parsed.
    fn turn_ticks(&self) -> i64 {
        (self.turn * 840_000_000.0).round() as i64
    }
}

fn binary_outcome(case: &Case) -> Outcome {
    let mut command = Command::new(env!("CARGO_BIN_EXE_gaitd"));
    command
        .arg("evaluate")
        .arg(&case.gait)
        .arg("--json")
        .arg("--moves")
        .arg(case.moves.to_string())
        .arg("--stability")
        .arg(case.stability)
        .arg("--model")
        .arg(case.model);
    if let Some(capabilities) = &case.capabilities {
        command.arg("--capabilities").arg(capabilities);
    }
    let output = command.output().expect("running gaitd evaluate");
    assert!(
        output.status.success(),
        "gaitd evaluate {} failed: {}",
        case.gait.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_slice(&output.stdout).expect("gaitd evaluate --json output");
    Outcome::of(&json, "gaitd evaluate")
}

/// Starts one Python run for all gaits sharing capabilities and move count.
fn spawn_python(
    gaits: &[PathBuf],
    capabilities: Option<&Path>,
    moves: u32,
    stability: &str,
    model: &str,
) -> Child {
    let mut command = Command::new("python3");
    command
        .arg(PYTHON_MODEL)
        .args(gaits)
        .arg("--json")
        .arg("--moves")
        .arg(moves.to_string())
        .arg("--stability")
        .arg(stability)
        .arg("--model")
        .arg(model);
    if let Some(capabilities) = capabilities {
        command.arg("--capabilities").arg(capabilities);
    }
    command
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starting python3")
}

/// The six-decimal string and the outcome model.py computed for each gait, in order.
fn python_results(child: Child, expected: usize) -> Vec<(String, Outcome)> {
    let output = child.wait_with_output().expect("waiting for python3");
    assert!(
        output.status.success(),
        "model.py failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let results: Vec<(String, Outcome)> = String::from_utf8(output.stdout)
        .expect("UTF-8 from model.py")
        .lines()
        .map(|line| {
            let json: serde_json::Value =
                serde_json::from_str(line).expect("a JSON line from model.py");
            let printed = json["fitness_6"].as_str().expect("fitness_6").to_owned();
            (printed, Outcome::of(&json, "model.py"))
        })
        .collect();
    assert_eq!(results.len(), expected, "model.py answered for every gait");
    results
}

fn python_available() -> bool {
    Command::new("python3")
        .arg("--version")
        .output()
        .is_ok_and(|output| output.status.success())
}

#[test]
fn python_reimplementation_from_the_page_agrees_with_gaitd_evaluate() {
    if !python_available() {
        let ci = std::env::var("CI").is_ok_and(|value| value == "true");
        assert!(
            !ci,
            "python3 is not on PATH; CI must have it to check docs/model.md against gaitd"
        );
        eprintln!("skipping: python3 is not on PATH (set up Python 3.11+ to run this check)");
        return;
    }
    let dir = tempfile::tempdir().expect("temporary directory");
    let mut groups = Vec::new();
    for (legs, seed) in [(6u32, 0x9e37_79b9_7f4a_7c15u64), (8, 0xd1b5_4a32_d192_ed03)] {
        let gait_paths: Vec<PathBuf> = gaits(legs, seed, 120)
            .iter()
            .enumerate()
            .map(|(index, text)| {
                let path = dir.path().join(format!("gait{legs}_{index:03}.txt"));
                std::fs::write(&path, text).expect("writing a gait file");
                path
            })
            .collect();
        for (index, (capabilities, moves)) in capability_groups(legs).into_iter().enumerate() {
            let capabilities_path = capabilities.map(|text| {
                let path = dir.path().join(format!("capabilities{legs}_{index}.toml"));
                std::fs::write(&path, text).expect("writing a capability file");
                path
            });
            // Version 2 on every group; the paper's model on the first six (the lift time does
            // not change it: the last groups check that too).
            groups.push((
                gait_paths.clone(),
                capabilities_path.clone(),
                moves,
                "standard",
                "v2",
            ));
            // Version 3 (section 14) on the defaults, a disabled leg, partial lifts below the
            // ground line and the lift times.
            if [0, 1, 3, 6, 7, 8, 9].contains(&index) {
                groups.push((
                    gait_paths.clone(),
                    capabilities_path.clone(),
                    moves,
                    "standard",
                    "v3",
                ));
            }
            // Version 4 (section 15, elastic loads) on the defaults, a disabled leg, uneven
            // rates (travel that the eight-legged shares do not divide: the rounding) and lift
            // times.
            if [0, 3, 5, 8].contains(&index) {
                groups.push((
                    gait_paths.clone(),
                    capabilities_path.clone(),
                    moves,
                    "standard",
                    "v4",
                ));
            }
            // Version 5 (section 16, moving footprints) on uneven rates (backs at tenths'
            // middles that are not whole quanta; the defaults are section 16's worked examples
            // and a third of tests/physics.rs's random legs), on the first 12 gaits: the literal
            // Python reading recomputes every new tenth's hull and shares at its footprints, a
            // hundred times version 4's cost.
            if index == 5 {
                groups.push((
                    gait_paths[..12].to_vec(),
                    capabilities_path.clone(),
                    moves,
                    "standard",
                    "v5",
                ));
                // Version 6 (section 17, the travel along the initial heading) on the same
                // cases: version 5's moves, each tenth's turn rounded to ticks, the total
                // straightened. Leg 0's and the last leg's own rates make even the symmetric
                // gaits turn.
                groups.push((
                    gait_paths[..12].to_vec(),
                    capabilities_path.clone(),
                    moves,
                    "standard",
                    "v6",
                ));
            }
            if index < 6 || index == 9 {
                groups.push((
                    gait_paths.clone(),
                    capabilities_path,
                    moves,
                    "standard",
                    "paper",
                ));
            }
        }
        // The `spread` stability reading changes only eight-legged scores; six legs check that.
        for model in ["v2", "v3", "paper"] {
            groups.push((gait_paths.clone(), None, 100, "spread", model));
        }
        // Version 6's factor near and past its zero: the left feet cannot stroke, so the first
        // three gaits (the tripods or quadripods) turn steadily, the four-move one by 680 u in
        // 134 moves (just short of the Pade approximant's root, 683.4 u), 690 u in 136 (past it,
        // within three track widths, 700 u) and 1010 u in 200 (beyond). Cheap: a handful of
        // distinct moves.
        let one_sided = dir.path().join(format!("one_sided{legs}.toml"));
        let left: String = (1..legs)
            .step_by(2)
            .map(|leg| format!("[leg.{leg}]\nhorizontal_rate = 0\n"))
            .collect();
        std::fs::write(&one_sided, format!("legs = {legs}\n{left}"))
            .expect("writing a capability file");
        for moves in [134, 136, 200] {
            groups.push((
                gait_paths[..3].to_vec(),
                Some(one_sided.clone()),
                moves,
                "standard",
                "v6",
            ));
        }
    }

    // The Python runs work while the binary runs below do.
    let pythons: Vec<Child> = groups
        .iter()
        .map(|(gait_paths, capabilities, moves, stability, model)| {
            spawn_python(
                gait_paths,
                capabilities.as_deref(),
                *moves,
                stability,
                model,
            )
        })
        .collect();
    let cases: Vec<Case> = groups
        .iter()
        .flat_map(|(gait_paths, capabilities, moves, stability, model)| {
            gait_paths.iter().map(|gait| Case {
                gait: gait.clone(),
                capabilities: capabilities.clone(),
                moves: *moves,
                stability,
                model,
            })
        })
        .collect();
    let workers = std::thread::available_parallelism()
        .map_or(2, |n| n.get())
        .min(4);
    let chunk = cases.len().div_ceil(workers);
    let from_binary: Vec<Outcome> = std::thread::scope(|scope| {
        let handles: Vec<_> = cases
            .chunks(chunk)
            .map(|part| scope.spawn(move || part.iter().map(binary_outcome).collect::<Vec<_>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|handle| handle.join().expect("worker thread"))
            .collect()
    });
    let from_python: Vec<(String, Outcome)> = pythons
        .into_iter()
        .zip(&groups)
        .flat_map(|(child, (gait_paths, _, _, _, _))| python_results(child, gait_paths.len()))
        .collect();

    let mut disagreements = Vec::new();
    let mut bit_exact = 0;
    let mut distinct = std::collections::BTreeSet::new();
    for ((case, binary), (python_printed, python)) in
        cases.iter().zip(&from_binary).zip(&from_python)
    {
        let binary_printed = format!("{:.6}", binary.fitness);
        distinct.insert(binary_printed.clone());
        if binary.fitness.to_bits() == python.fitness.to_bits() {
            bit_exact += 1;
        }
        // Every version's total is compared in ticks; version 6's turn too, in whole ticks (the
        // sum of every tenth's rounded push, docs/model.md section 17), which it is scored by.
        let ticks_differ = binary.ticks != python.ticks;
        let v6 = case.model == "v6";
        let turn_differs = v6 && binary.turn_ticks() != python.turn_ticks();
        if &binary_printed != python_printed || ticks_differ || turn_differs {
            disagreements.push(format!(
                "{} (capabilities {:?}, {} moves, {} stability, model {}): gaitd {binary_printed} \
                 (ticks {:?}, turn {:?}), model.py {python_printed} (ticks {:?}, turn {:?})\n{}",
                case.gait.display(),
                case.capabilities
                    .as_ref()
                    .map(|path| std::fs::read_to_string(path).unwrap_or_default()),
                case.moves,
                case.stability,
                case.model,
                binary.ticks,
                binary.turn,
                python.ticks,
                python.turn,
                std::fs::read_to_string(&case.gait).unwrap_or_default(),
            ));
        }
    }
    eprintln!(
        "{} cases, {} distinct fitness values, {bit_exact} bit-identical doubles, every total \
         equal in ticks",
        cases.len(),
        distinct.len()
    );
    // Guard against a generator that produces only trivial gaits: the comparison would prove nothing.
    assert!(
        distinct.len() > 100,
        "only {} distinct fitness values",
        distinct.len()
    );
    assert!(
        disagreements.is_empty(),
        "{} of {} cases disagree (compare with `gaitd evaluate GAIT --trace --json` and \
         `model.py GAIT --trace --json`):\n{}",
        disagreements.len(),
        cases.len(),
        disagreements
            .iter()
            .take(5)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
}
