//! `amend plan` and `amend sim` as a user meets them: a plan that converges, and a clear error
//! with nothing on stdout for every bad input.

use std::path::PathBuf;

use assert_cmd::Command;

fn amend() -> Command {
    Command::cargo_bin("amend").unwrap()
}

fn repo(path: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
        .display()
        .to_string()
}

/// Runs `amend ARGS`; asserts failure, empty stdout, and every needle on stderr.
fn refused(args: &[&str], needles: &[&str]) {
    let out = amend().args(args).output().unwrap();
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(!out.status.success(), "expected failure: {args:?}");
    assert!(
        out.stdout.is_empty(),
        "partial output: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    for needle in needles {
        assert!(stderr.contains(needle), "stderr lacks {needle:?}: {stderr}");
    }
}

#[test]
fn plans_the_study_task_and_writes_json() {
    let dir = tempfile::tempdir().unwrap();
    let out_file = dir.path().join("xi.json");
    let out = amend()
        .args([
            "plan",
            "--scene",
            &repo("scenes/study_wide.toml"),
            "--weights",
            "table=8,over_table=4,laptop=20",
            "--waypoints",
            "15",
            "--json",
        ])
        .args(["--out", out_file.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["status"]["status"], "converged");
    assert_eq!(
        report["trajectory"]["waypoints"].as_array().unwrap().len(),
        15
    );
    assert!(report["cost"]["total"].as_f64().unwrap() > 0.0);
    // The arm passes over the table, within the reporting horizon (0.1 m beyond the margin).
    let closest = report["min_constraint"].as_f64().unwrap();
    assert!((0.0..0.1).contains(&closest), "{closest}");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_file).unwrap()).unwrap();
    assert_eq!(written, report["trajectory"]);

    // The written trajectory warm-starts the next plan, which is no worse.
    let again = amend()
        .args([
            "plan",
            "--scene",
            &repo("scenes/study_wide.toml"),
            "--weights",
            "table=8,over_table=4,laptop=20",
            "--json",
        ])
        .args(["--init", out_file.to_str().unwrap(), "--restarts", "0"])
        .output()
        .unwrap();
    assert!(again.status.success());
    let again: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    let again_closest = again["min_constraint"].as_f64().unwrap();
    assert!(
        (again_closest - closest).abs() < 1e-6,
        "{again_closest} vs {closest}"
    );
    assert!(
        again["cost"]["total"].as_f64().unwrap()
            <= report["cost"]["total"].as_f64().unwrap() + 1e-9
    );
}

#[test]
fn plan_refuses_bad_input() {
    let scene = repo("scenes/study_wide.toml");
    let cases: [(&[&str], &[&str]); 9] = [
        (
            &["--duration", "1"],
            &["must move", "the duration 1 s is too short"],
        ),
        (&["--duration", "0"], &["duration is 0", "seconds > 0"]),
        (&["--weights", "tabel=1"], &["tabel", "table"]),
        (
            &["--weights", "table=nan"],
            &["weight of table is NaN", "finite"],
        ),
        (&["--weights", "table=inf"], &["weight of table is inf"]),
        (
            &["--weights", "table"],
            &["'table' is not of the form name=value"],
        ),
        (&["--weights", "table=high"], &["'high', expected a number"]),
        (
            &["--waypoints", "2"],
            &["'2' is not a whole number of waypoints, at least 3"],
        ),
        (
            &["--weights", "efficiency=-3"],
            &["efficiency weight -3", "expected a total > 0"],
        ),
    ];
    for (extra, needles) in cases {
        let mut args = vec!["plan", "--scene", &scene];
        args.extend_from_slice(extra);
        refused(&args, needles);
    }
    refused(
        &["plan", "--scene", "/no/such/scene.toml"],
        &["/no/such/scene.toml"],
    );

    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(&scene).unwrap();
    // A start sunk into the table, as joint angles: the arm folded down.
    let start = base.find("[start]").unwrap();
    let goal = base.find("[goal]").unwrap();
    let low = format!(
        "{}[start]\nq = [5.62, 4.4, -0.24, 1.08, -3.13, 3.77, 3.16]\n\n{}",
        &base[..start],
        &base[goal..]
    );
    let path = dir.path().join("low.toml");
    std::fs::write(&path, low).unwrap();
    refused(
        &["plan", "--scene", path.to_str().unwrap()],
        &["start is not admissible", "table"],
    );
    // A start outside joint 2's limits.
    let wild = format!(
        "{}[start]\nq = [5.62, 0.2, -0.24, 1.08, -3.13, 3.77, 3.16]\n\n{}",
        &base[..start],
        &base[goal..]
    );
    std::fs::write(&path, wild).unwrap();
    refused(
        &["plan", "--scene", path.to_str().unwrap()],
        &["j2s7s300_joint_2", "0.2"],
    );
    // A goal pose out of reach.
    let far = format!("{}[goal]\nposition = [-2.0, 0.0, 0.5]\n", &base[..goal]);
    std::fs::write(&path, far).unwrap();
    refused(
        &["plan", "--scene", path.to_str().unwrap()],
        &["goal", "tip pose [-2.0, 0.0, 0.5]"],
    );
}

#[test]
fn sim_refuses_bad_input() {
    refused(
        &["sim", "--profile", "huge"],
        &["no built-in profile 'huge'", "paper, quick"],
    );
    refused(
        &["sim", "--profile", "quick", "--shard", "3/2"],
        &["shard '3/2'", "1 <= I <= N"],
    );
    refused(
        &["sim", "--profile", "quick", "--shard", "two"],
        &["not of the form I/N"],
    );
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("bad.toml");
    std::fs::write(&config, "norms = [\"taxicab\"]\n").unwrap();
    refused(
        &["sim", "--config", config.to_str().unwrap()],
        &["bad.toml", "line 1", "unknown norm 'taxicab'"],
    );
    std::fs::write(&config, "users = [\"lazy\"]\n").unwrap();
    refused(
        &["sim", "--config", config.to_str().unwrap()],
        &["bad.toml", "lazy"],
    );
    std::fs::write(&config, "environments = 0\n").unwrap();
    refused(
        &["sim", "--config", config.to_str().unwrap()],
        &["environments is 0", "positive"],
    );
    // Empty grids, an empty norm list, a reversed beta range, a field of the wrong type.
    let cases = [
        ("types = []\n", "types is []"),
        ("norms = []\n", "expected a non-empty list of norms"),
        ("[tuning]\nbeta_count = 0\n", "tuning.beta_count is 0"),
        (
            "[tuning]\nbeta_min = 10.0\nbeta_max = 1.0\n",
            "expected 0 < beta_min <= beta_max",
        ),
        ("seed = \"x\"\n", "line 1, column 8"),
    ];
    for (text, needle) in cases {
        std::fs::write(&config, text).unwrap();
        refused(&["sim", "--config", config.to_str().unwrap()], &[needle]);
    }
    refused(
        &[
            "sim",
            "merge",
            "--out",
            dir.path().join("m").to_str().unwrap(),
            dir.path().to_str().unwrap(),
        ],
        &["not a results directory"],
    );
    refused(&["figures", dir.path().to_str().unwrap()], &["results.csv"]);
}

/// `amend sim tune` once, then a shard that takes the tuning and does not tune again.
#[test]
fn a_shard_takes_the_tuning_of_sim_tune() {
    let dir = tempfile::tempdir().unwrap();
    let tuning = dir.path().join("tuning");
    let out = amend()
        .args([
            "sim",
            "tune",
            "--profile",
            "quick",
            "--out",
            tuning.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(tuning.join("tuning.json").is_file() && tuning.join("config.toml").is_file());
    let shard = dir.path().join("shard-1");
    let out = amend()
        .args(["sim", "--profile", "quick", "--shard", "1/2", "--json"])
        .args([
            "--tuning",
            tuning.to_str().unwrap(),
            "--out",
            shard.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["tuning_stats"]["runs"], 0, "the shard tuned again");
    assert!(summary["evaluation_stats"]["runs"].as_u64().unwrap() > 0);

    // The shard's norms compared, cell by cell (the quick profile has adaptive too).
    let out = amend()
        .args(["sim", "compare", shard.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cells: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells = cells.as_array().unwrap();
    assert!(!cells.is_empty());
    for cell in cells {
        let k = cell["norms"].as_array().unwrap().len();
        assert_eq!(cell["pairs"].as_array().unwrap().len(), k * (k - 1) / 2);
        for pair in cell["pairs"].as_array().unwrap() {
            let (p, holm) = (
                pair["p"].as_f64().unwrap(),
                pair["p_holm"].as_f64().unwrap(),
            );
            assert!((0.0..=1.0).contains(&p) && holm >= p - 1e-15, "{pair}");
        }
    }
    assert!(cells.iter().any(|c| {
        c["norms"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n["norm"] == "adaptive")
    }));
    refused(
        &[
            "sim",
            "compare",
            shard.to_str().unwrap(),
            "--learner",
            "nobody",
        ],
        &["has no runs of learner 'nobody'"],
    );
    refused(
        &["sim", "compare", shard.to_str().unwrap(), "--alpha", "-1"],
        &["alpha is -1, expected a level in (0, 1)"],
    );
    refused(
        &["sim", "compare", tuning.to_str().unwrap()],
        &["results.csv"],
    );
    let elsewhere = dir.path().join("paper");
    refused(
        &[
            "sim",
            "--profile",
            "paper",
            "--tuning",
            tuning.to_str().unwrap(),
            "--out",
            elsewhere.to_str().unwrap(),
        ],
        &["its tuning was made for another configuration"],
    );
}

/// `amend sim optima`: one entry per evaluation environment (4 cells x 4 environments in the
/// quick profile), counts that add up per cell, and a family the configuration refuses by name.
#[test]
fn sim_optima_counts_every_environment() {
    let out = amend()
        .args(["sim", "optima", "--profile", "quick", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let environments = v["environments"].as_array().unwrap();
    assert_eq!(environments.len(), 16);
    for e in environments {
        let kind = e["kind"].as_str().unwrap();
        assert!(["detour", "re-timing", "straight"].contains(&kind), "{e}");
        let (along, sideways) = (
            e["departure"]["along"].as_f64().unwrap(),
            e["departure"]["sideways"].as_f64().unwrap(),
        );
        assert_eq!(
            kind == "detour",
            sideways >= along && along.max(sideways) >= 1e-3
        );
    }
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 4);
    for c in cells {
        let n = |k: &str| c[k].as_u64().unwrap();
        assert_eq!(
            n("detours") + n("retimings") + n("straight"),
            n("environments")
        );
        assert_eq!(n("environments"), 4);
    }
    let text = amend()
        .args(["sim", "optima", "--profile", "quick"])
        .output()
        .unwrap();
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(
        text.contains("re-timings") && text.contains("1 x 1 (0)"),
        "{text}"
    );

    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "family = \"maze\"\n").unwrap();
    refused(
        &["sim", "optima", "--config", bad.to_str().unwrap()],
        &["maze", "paper", "detour"],
    );
}
