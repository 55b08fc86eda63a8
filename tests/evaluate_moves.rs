//! `gaitd evaluate --moves N`: exact for every N it accepts, and a clear refusal (exit status 2)
//! beyond the model's exact limit (issue 8: the tick sum used to overflow past about 1.1e9 moves).

use std::path::Path;
use std::process::Command;

fn evaluate(gait: &Path, moves: &str) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gaitd"))
        // The paper's model, whose tripod scores exactly 9.5 on every move.
        .args(["evaluate", "--model", "paper", "--json", "--moves", moves])
        .arg(gait)
        .output()
        .expect("gaitd runs")
}

fn tripod_file(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("tripod.txt");
    std::fs::write(
        &path,
        "-1\n100101101001\n100101101001\n011010010110\n011010010110\n",
    )
    .unwrap();
    path
}

#[test]
fn the_tripod_is_exact_up_to_the_limit_and_refused_beyond() {
    let dir = tempfile::tempdir().unwrap();
    let gait = tripod_file(dir.path());
    let model = gaitd::model::Model::paper(&gaitd::capabilities::Capabilities::defaults(
        gaitd::body::BodyPlan::Six,
    ))
    .unwrap();
    let limit = model.max_exact_moves();
    for moves in [1, 100, limit - 1, limit] {
        let out = evaluate(&gait, &moves.to_string());
        assert!(out.status.success(), "--moves {moves}: {out:?}");
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(report["moves"], moves);
        assert_eq!(report["fitness"], 9.5, "--moves {moves}");
    }
    for moves in [limit as u64 + 1, 1_200_000_000, u32::MAX as u64] {
        let out = evaluate(&gait, &moves.to_string());
        assert_eq!(out.status.code(), Some(2), "--moves {moves}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains(&format!("at most {limit} moves")),
            "--moves {moves}: {stderr}"
        );
        assert!(out.stdout.is_empty());
    }
    for moves in ["0", "4294967296", "-1"] {
        let out = evaluate(&gait, moves);
        assert_eq!(out.status.code(), Some(2), "--moves {moves}");
    }
}
