//! `amend bench ...` refuses a bad `--budget` before timing anything, with nothing on stdout.
//! (The benchmarks themselves are run by hand on a release build; their figures are in
//! docs/PERFORMANCE.md.)

use assert_cmd::Command;

#[test]
fn every_timing_benchmark_refuses_a_bad_budget() {
    for bench in ["extrapolate", "kinematics", "plan", "adaptive"] {
        for bad in ["0", "-1", "nan", "inf"] {
            let out = Command::cargo_bin("amend")
                .unwrap()
                .args(["bench", bench, &format!("--budget={bad}")])
                .output()
                .unwrap();
            let stderr = String::from_utf8(out.stderr).unwrap();
            assert!(!out.status.success(), "{bench} --budget={bad} ran");
            assert!(out.stdout.is_empty(), "{bench} --budget={bad} printed");
            assert!(
                stderr.contains("expected a positive number of seconds"),
                "{bench} --budget={bad}: {stderr}"
            );
        }
    }
}

/// The planner's status is written by its stable name (`converged`, ...), as the results CSV and
/// the studio's database write it, never as a Rust Debug string.
#[test]
fn bench_plan_writes_each_status_by_its_name() {
    let out = Command::cargo_bin("amend")
        .unwrap()
        .args(["bench", "plan", "--budget=0.001", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = report["study_task"].as_array().expect("study_task rows");
    assert!(!rows.is_empty());
    let names = [
        "converged",
        "iteration-limit",
        "infeasible",
        "infeasible-start",
        "infeasible-goal",
        "numerical-failure",
    ];
    for row in rows {
        let status = row["status"].as_str().expect("a status string");
        assert!(
            names.contains(&status),
            "status {status:?} is not a Status name"
        );
    }
}

/// `amend toy-world` runs deterministically from its flags and refuses bad ones by name.
#[test]
fn toy_world_runs_small_and_refuses_bad_flags() {
    let run = |args: &[&str]| {
        Command::cargo_bin("amend")
            .unwrap()
            .arg("toy-world")
            .args(args)
            .output()
            .unwrap()
    };
    let small = [
        "--worlds", "2", "--noise", "0.01", "--order", "random", "--after", "3,2", "--json",
    ];
    let out = run(&small);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells = report["cells"].as_array().expect("cells");
    assert_eq!(cells.len(), 6, "one per true norm");
    assert_eq!(report["settings"]["checkpoints"], serde_json::json!([2, 3]));
    for cell in cells {
        assert_eq!(cell["ratio"].as_array().unwrap().len(), 2);
        assert_eq!(cell["fixed"].as_array().unwrap().len(), 6);
    }
    assert_eq!(
        run(&small).stdout,
        out.stdout,
        "the same seed, the same report"
    );
    for (args, needle) in [
        (vec!["--worlds", "0"], "--worlds is 0"),
        (vec!["--noise=-0.1"], "--noise has -0.1"),
        (vec!["--after", "0,5"], "--after has 0"),
        (vec!["--order", "nearest"], "invalid value 'nearest'"),
    ] {
        let out = run(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && out.stdout.is_empty(),
            "{args:?} ran"
        );
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}
