//! The `amend extrapolate` and `amend propagation` commands as a user meets them: JSON in,
//! JSON out, and a clear error with nothing on stdout for every bad input.

use std::io::Write;

use assert_cmd::Command;

fn amend() -> Command {
    Command::cargo_bin("amend").unwrap()
}

/// Runs `amend extrapolate ARGS` on `request`; returns (success, stdout, stderr).
fn extrapolate(args: &[&str], request: &str) -> (bool, String, String) {
    let out = amend()
        .arg("extrapolate")
        .args(args)
        .write_stdin(request)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

/// Asserts that the command failed, printed nothing on stdout, and said `needle` on stderr.
fn refused(args: &[&str], request: &str, needles: &[&str]) {
    let (ok, stdout, stderr) = extrapolate(args, request);
    assert!(!ok, "expected failure for {request}");
    assert!(stdout.is_empty(), "partial output on stdout: {stdout}");
    for needle in needles {
        assert!(stderr.contains(needle), "stderr lacks {needle:?}: {stderr}");
    }
}

const FIVE_ZEROS: &str = r#"{"waypoints": [[0, 0], [0, 0], [0, 0], [0, 0], [0, 0]]}"#;

fn request(corrections: &str) -> String {
    format!(r#"{{"trajectory": {FIVE_ZEROS}, "corrections": {corrections}}}"#)
}

#[test]
fn velocity_extrapolates_a_tent() {
    let (ok, stdout, stderr) = extrapolate(
        &["--norm", "velocity"],
        &request(r#"[{"index": 2, "q": [1, -2]}]"#),
    );
    assert!(ok, "{stderr}");
    let value: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let rows = value["trajectory"]["waypoints"].as_array().unwrap();
    let expected = [
        [0.0, 0.0],
        [0.5, -1.0],
        [1.0, -2.0],
        [0.5, -1.0],
        [0.0, 0.0],
    ];
    for (row, want) in rows.iter().zip(expected) {
        for (v, w) in row.as_array().unwrap().iter().zip(want) {
            assert!((v.as_f64().unwrap() - w).abs() < 1e-15, "{stdout}");
        }
    }
}

#[test]
fn every_built_in_norm_and_the_free_goal_run() {
    for norm in [
        "euclidean",
        "velocity",
        "acceleration",
        "jerk",
        "rbf:1",
        "rbf:2.5",
    ] {
        for extra in [&[][..], &["--free-goal"][..]] {
            let mut args = vec!["--norm", norm];
            args.extend_from_slice(extra);
            let (ok, stdout, stderr) =
                extrapolate(&args, &request(r#"[{"index": 3, "q": [1, 1]}]"#));
            assert!(ok, "{norm} {extra:?}: {stderr}");
            assert!(
                stdout.starts_with(r#"{"trajectory":{"waypoints":"#),
                "{stdout}"
            );
        }
    }
    let (ok, _, stderr) = extrapolate(
        &["--norm", "velocity", "--free-goal"],
        &request(r#"[{"index": 4, "q": [1, 1]}]"#),
    );
    assert!(ok, "a free goal may be corrected: {stderr}");
}

#[test]
fn refuses_bad_corrections() {
    let v = &["--norm", "velocity"][..];
    refused(
        v,
        &request(r#"[{"index": 0, "q": [1, 1]}]"#),
        &["index 0", "start is fixed"],
    );
    refused(
        v,
        &request(r#"[{"index": 4, "q": [1, 1]}]"#),
        &["index 4", "goal is fixed", "--free-goal"],
    );
    refused(
        &["--norm", "velocity", "--free-goal"],
        &request(r#"[{"index": 0, "q": [1, 1]}]"#),
        &["start is fixed"],
    );
    refused(
        v,
        &request(r#"[{"index": 9, "q": [1, 1]}]"#),
        &["index 9 is out of range", "5 waypoints"],
    );
    refused(
        v,
        &request(r#"[{"index": 2, "q": [1, 1]}, {"index": 2, "q": [0, 1]}]"#),
        &["waypoint 2 is corrected twice"],
    );
    refused(
        v,
        &request(r#"[{"index": 2, "q": [1]}]"#),
        &["1 joint values, expected 2"],
    );
    refused(v, &request("[]"), &["no corrections"]);
}

#[test]
fn refuses_bad_trajectories_and_numbers() {
    let v = &["--norm", "velocity"][..];
    refused(
        v,
        r#"{"trajectory": {"waypoints": [[0], [1]]}, "corrections": [{"index": 1, "q": [0]}]}"#,
        &["at least 3 waypoints", "got 2"],
    );
    refused(
        v,
        r#"{"trajectory": {"waypoints": [[0, 1], [1], [2, 3]]}, "corrections": []}"#,
        &["waypoint 1 has 1 joint values, expected 2"],
    );
    // JSON has no NaN; a NaN token is malformed input, located by line and column.
    refused(
        v,
        "{\"trajectory\": {\"waypoints\": [[0], [NaN], [0]]},\n \"corrections\": []}",
        &["expected value at line 1 column 37"],
    );
    // An overflowing literal is infinity, which JSON cannot carry either.
    refused(
        v,
        &request(r#"[{"index": 2, "q": [1e999, 0]}]"#),
        &["number out of range", "line 1"],
    );
    refused(v, "{\"trajectory\": \n  [1, 2]", &["line 2 column"]);
    refused(
        v,
        &request(r#"[{"index": 2, "q": [1, 1], "weight": 3}]"#),
        &["unknown field `weight`"],
    );
}

#[test]
fn refuses_bad_norms() {
    let r = request(r#"[{"index": 2, "q": [1, 1]}]"#);
    refused(
        &["--norm", "rbf:0"],
        &r,
        &["sigma is 0", "finite number > 0"],
    );
    refused(&["--norm", "rbf:-3"], &r, &["sigma is -3"]);
    refused(&["--norm", "rbf:inf"], &r, &["sigma is inf"]);
    refused(
        &["--norm", "cosine"],
        &r,
        &["unknown norm 'cosine'", "euclidean, velocity"],
    );
    refused(&["--norm", "custom-a"], &r, &["needs --matrix FILE"]);
}

#[test]
fn refuses_ill_conditioned_kernel_systems_and_says_what_to_do() {
    let waypoints = vec!["[0]"; 21].join(",");
    let corrections = (1..=4)
        .map(|t| format!(r#"{{"index": {t}, "q": [1]}}"#))
        .collect::<Vec<_>>()
        .join(",");
    let r = format!(
        r#"{{"trajectory": {{"waypoints": [{waypoints}]}}, "corrections": [{corrections}]}}"#
    );
    refused(
        &["--norm", "rbf:5"],
        &r,
        &[
            "rbf:5",
            "[0, 1, 2, 3, 4, 20]",
            "condition number",
            "use a smaller sigma",
        ],
    );
}

fn matrix_file(rows: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::NamedTempFile::new().unwrap();
    f.write_all(rows.as_bytes()).unwrap();
    f
}

#[test]
fn custom_matrices_are_checked() {
    let r = request(r#"[{"index": 2, "q": [1, 1]}]"#);
    let identity5 = "[[1,0,0,0,0],[0,1,0,0,0],[0,0,1,0,0],[0,0,0,1,0],[0,0,0,0,1]]";
    let good = matrix_file(identity5);
    let path = good.path().to_str().unwrap();
    let (ok, stdout, stderr) = extrapolate(&["--norm", "custom-a", "--matrix", path], &r);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("[0.0,0.0],[1.0,1.0],[0.0,0.0]"),
        "identity is Euclidean: {stdout}"
    );
    let (ok, _, stderr) = extrapolate(&["--norm", "custom-kernel", "--matrix", path], &r);
    assert!(ok, "{stderr}");

    let cases = [
        (
            "[[1,0,0],[0,1],[0,0,1]]",
            "not square: 3 rows, row 1 has 2 entries",
        ),
        (
            "[[2,0,0],[0,2,0],[0,0,2]]",
            "is 3 x 3, but the trajectory has 5 waypoints",
        ),
        (
            "[[2,1,0,0,0],[0,2,0,0,0],[0,0,2,0,0],[0,0,0,2,0],[0,0,0,0,2]]",
            "not symmetric: entry (1, 0) is 0 but (0, 1) is 1",
        ),
        (
            "[[1,2,0,0,0],[2,1,0,0,0],[0,0,1,0,0],[0,0,0,1,0],[0,0,0,0,1]]",
            "not positive definite",
        ),
        ("[[1, 0], \"x\"]", "not a JSON list of rows"),
    ];
    for (rows, needle) in cases {
        let file = matrix_file(rows);
        refused(
            &[
                "--norm",
                "custom-a",
                "--matrix",
                file.path().to_str().unwrap(),
            ],
            &r,
            &[needle],
        );
    }
    refused(
        &["--norm", "velocity", "--matrix", path],
        &r,
        &["only for --norm custom-a"],
    );
    refused(
        &["--norm", "custom-a", "--matrix", "/no/such/file.json"],
        &r,
        &["cannot read the matrix file"],
    );
}

#[test]
fn propagation_prints_json_and_csv() {
    let out = amend()
        .args([
            "propagation",
            "--norm",
            "velocity",
            "--waypoints",
            "5",
            "--at",
            "1",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let value: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(value["norm"], "velocity");
    let w: Vec<f64> = value["weights"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    for (a, b) in w.iter().zip([0.0, 1.0, 2.0 / 3.0, 1.0 / 3.0, 0.0]) {
        assert!((a - b).abs() < 1e-15);
    }

    let out = amend()
        .args([
            "propagation",
            "--norm",
            "rbf:3",
            "--waypoints",
            "21",
            "--at",
            "10",
            "--format",
            "csv",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "index,weight");
    assert_eq!(lines.len(), 22);
    assert_eq!(lines[11], "10,1");

    let out = amend()
        .args([
            "propagation",
            "--norm",
            "velocity",
            "--waypoints",
            "5",
            "--at",
            "4",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(out.stdout.is_empty());
    assert!(
        String::from_utf8(out.stderr)
            .unwrap()
            .contains("goal is fixed")
    );
}

/// `--norm adaptive` with a history: the corrections follow a wide bump, so the belief ends on
/// the wide kernel; the answer passes through the correction; the belief sums to 1.
#[test]
fn adaptive_learns_the_norm_from_a_history() {
    let bump = |t: usize| (std::f64::consts::PI * t as f64 / 20.0).sin();
    let zeros = serde_json::json!({"waypoints": vec![vec![0.0]; 21]});
    let history: Vec<serde_json::Value> = [10, 6, 14, 3]
        .iter()
        .map(|&t| {
            serde_json::json!({"trajectory": zeros, "corrections": [{"index": t, "q": [bump(t)]}]})
        })
        .collect();
    let request = serde_json::json!({
        "trajectory": zeros,
        "corrections": [{"index": 17, "q": [bump(17)]}],
        "history": history,
    });
    let (ok, stdout, stderr) = extrapolate(
        &["--norm", "adaptive:euclidean,rbf:3"],
        &request.to_string(),
    );
    assert!(ok, "{stderr}");
    let value: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(value["belief"]["mode"], "rbf:3", "{stdout}");
    assert_eq!(
        value["belief"]["candidates"],
        serde_json::json!(["euclidean", "rbf:3"])
    );
    let p: Vec<f64> = value["belief"]["probabilities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(
        (p.iter().sum::<f64>() - 1.0).abs() < 1e-12 && p[1] > 0.9,
        "{p:?}"
    );
    assert_eq!(
        value["trajectory"]["waypoints"][17][0].as_f64(),
        Some(bump(17))
    );

    // A fixed norm does not read a history; a bad history entry is named.
    let (ok, _, stderr) = extrapolate(&["--norm", "velocity"], &request.to_string());
    assert!(
        !ok && stderr.contains("only --norm adaptive reads"),
        "{stderr}"
    );
    let bad = serde_json::json!({
        "trajectory": zeros,
        "corrections": [{"index": 17, "q": [0.1]}],
        "history": [{"trajectory": zeros, "corrections": [{"index": 20, "q": [0.1]}]}],
    });
    refused(
        &["--norm", "adaptive"],
        &bad.to_string(),
        &["history entry 0 is refused", "the goal is fixed"],
    );
    refused(
        &["--norm", "adaptive:velocity,velocity"],
        &request.to_string(),
        &["'velocity' is a candidate twice"],
    );
    // No new correction is refused as under a fixed norm, history or not.
    let empty = serde_json::json!({"trajectory": zeros, "corrections": [], "history": history});
    refused(
        &["--norm", "adaptive"],
        &empty.to_string(),
        &["no corrections given"],
    );
    refused(
        &["--norm", "velocity"],
        &self::request("[]"),
        &["no corrections given"],
    );
    refused(
        &["--norm", "adaptive:"],
        &request.to_string(),
        &["needs at least one candidate norm"],
    );
    let (ok, _, stderr) = amend()
        .args([
            "propagation",
            "--norm",
            "adaptive",
            "--waypoints",
            "9",
            "--at",
            "4",
        ])
        .output()
        .map(|o| (o.status.success(), (), String::from_utf8(o.stderr).unwrap()))
        .unwrap();
    assert!(
        !ok && stderr.contains("does not take: give a fixed norm"),
        "{stderr}"
    );
}
