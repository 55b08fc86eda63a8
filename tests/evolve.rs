//! `gaitd evolve` end to end: serial and parallel runs agree, and the output files are written.

use std::process::Command;

fn evolve(args: &[&str]) -> serde_json::Value {
    let output = Command::new(env!("CARGO_BIN_EXE_gaitd"))
        .arg("evolve")
        .args(args)
        .output()
        .expect("gaitd runs");
    assert!(
        output.status.success(),
        "gaitd evolve {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let mut report: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    // Wall-clock time is the one thing allowed to differ.
    for run in report["runs"].as_array_mut().expect("runs") {
        run.as_object_mut().unwrap().remove("seconds");
    }
    report
}

#[test]
fn parallel_runs_equal_serial_runs() {
    let common = [
        "--legs",
        "8",
        "--runs",
        "3",
        "--generations",
        "25",
        "--population",
        "24",
        "--seed",
        "5",
        "--json",
    ];
    let serial = evolve(&[&common[..], &["--jobs", "1"]].concat());
    let parallel = evolve(&[&common[..], &["--jobs", "3"]].concat());
    assert_eq!(serial, parallel);
    let seeds: Vec<u64> = serial["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["seed"].as_u64().unwrap())
        .collect();
    assert_eq!(seeds, vec![5, 6, 7]);
}

#[test]
fn out_directory_gets_the_gait_snapshots_and_curve() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let output = Command::new(env!("CARGO_BIN_EXE_gaitd"))
        .args([
            "evolve",
            "--legs",
            "6",
            "--generations",
            "20",
            "--population",
            "16",
        ])
        // A given reference: the default one is the model's certified optimum, which version 2's
        // six legs take about 15 s to solve in a debug build.
        .args(["--reference", "5.0"])
        .args(["--runs", "2", "--no-dfs", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = std::fs::read_to_string(out.join("best.txt")).unwrap();
    let gait = gaitd::gait::Gait::parse(&text).unwrap();
    let json = std::fs::read_to_string(out.join("best.json")).unwrap();
    assert_eq!(gaitd::gait::Gait::from_json(&json).unwrap(), gait);
    let csv = std::fs::read_to_string(out.join("snapshots.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(
        rows[0],
        "run,seed,generation,best_fitness,fraction_of_reference"
    );
    // Two runs, snapshots at generations 0 and 10 (20 is not a paper snapshot generation).
    assert_eq!(rows.len(), 1 + 2 * 2);
    let svg = std::fs::read_to_string(out.join("curve.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("generation"));
}

#[test]
fn bad_flags_are_refused_with_the_value() {
    let output = Command::new(env!("CARGO_BIN_EXE_gaitd"))
        .args(["evolve", "--legs", "6", "--population", "1"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("population = 1"), "{stderr}");
}

#[test]
fn seed_optimum_puts_the_certified_witness_in_the_initial_population() {
    // The paper's model: a debug build solves its optimum in about a second, version 2's in
    // about 15 s; seeding does not depend on the model.
    let common = [
        "--model",
        "paper",
        "--legs",
        "6",
        "--runs",
        "2",
        "--generations",
        "5",
        "--population",
        "24",
        "--seed",
        "3",
        "--json",
    ];
    let alone = evolve(&common);
    let seeded = evolve(&[&common[..], &["--seed-optimum"]].concat());
    for run in alone["runs"].as_array().unwrap() {
        assert_eq!(run["seeded"], 0);
    }
    for run in seeded["runs"].as_array().unwrap() {
        // The long-run witness (the tripod) fits the chromosome; the 100-move one does not.
        assert_eq!(run["seeded"], 1, "{run}");
        assert_eq!(run["reached_reference_at"], 0, "{run}");
        assert!(run["final_fitness"].as_f64().unwrap() >= 9.5, "{run}");
    }
    // Deterministic like any run.
    assert_eq!(seeded, evolve(&[&common[..], &["--seed-optimum"]].concat()));
}
