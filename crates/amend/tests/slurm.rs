//! The Slurm workflow of docs/SIMULATION.md on a real Slurm: the documented job scripts
//! (`tune.sbatch` and `shards.sbatch`, taken from the document as they are) run a small
//! sweep, the tuning job first and an array of shards with `--dependency=afterok` on it; the
//! test waits for them (squeue, with a timeout), checks that every job completed and that no
//! shard started before the tuning ended or tuned again, merges the shards with
//! `amend sim merge` and checks that the merged files equal a single `amend sim` run of the
//! same configuration byte for byte.
//!
//! The cluster: one that answers already (`sinfo` works, through SLURM_CONF or
//! /etc/slurm/slurm.conf) is used as it is; otherwise, as root, the test starts a throwaway
//! single-node cluster with tests/slurm/cluster (which installs Debian's slurm-wlm and munge
//! if missing; `scripts/test` installs them beforehand) and stops it at the end. Anyone else
//! gets a printed skip message, and AMEND_SLURM=0 skips it too.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A sweep of a few seconds: two cells, three environments, two norms and adaptive.
const CONFIG: &str = r#"# The Slurm test's sweep (crates/amend/tests/slurm.rs).
seed = 2019
waypoints = 11
iterations = 3
environments = 3
types = [1, 3]
instances = [1]
norms = ["euclidean", "velocity", "adaptive"]
users = ["largest"]

[tuning]
environments = 1
beta_min = 1.0
beta_max = 100.0
beta_count = 3

[planner]
restarts = 1

[study]
enabled = false
"#;

/// Shards in the array: more than the node's cores, so some wait for a free one.
const SHARDS: usize = 3;

/// How long the jobs may take, queueing included (they need a few seconds).
const JOBS_TIMEOUT: Duration = Duration::from_secs(90);

/// A line on the terminal: written to stderr directly, so the test harness does not capture
/// it (a skip or the cluster used is worth seeing in a passing run).
fn say(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

fn helper() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/slurm/cluster")
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

/// The cluster the jobs run on; one the test started is stopped when this is dropped.
struct Cluster {
    /// SLURM_CONF of a cluster the test started, and its directory.
    own: Option<(PathBuf, tempfile::TempDir)>,
}

impl Cluster {
    /// A cluster that answers, or one started here (as root); None, with the reason printed,
    /// when neither can be had.
    fn get() -> Option<Cluster> {
        let answers = Command::new("bash")
            .arg(helper())
            .arg("answers")
            .stdin(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if answers {
            say("the Slurm test runs on the Slurm cluster that answers here (sinfo works)");
            return Some(Cluster { own: None });
        }
        if !is_root() {
            say(
                "the Slurm test needs root to install and start Slurm, or a working sinfo; skipped \
                 (as root, `cargo test -p amend --test slurm` or scripts/test runs it)",
            );
            return None;
        }
        let dir = tempfile::Builder::new()
            .prefix("amend-slurm-")
            .tempdir()
            .expect("a temporary directory");
        let out = Command::new("bash")
            .arg(helper())
            .arg("start")
            .arg(dir.path())
            .arg(std::process::id().to_string())
            .stdin(Stdio::null())
            .output()
            .expect("tests/slurm/cluster runs");
        assert!(
            out.status.success(),
            "tests/slurm/cluster could not start a single-node Slurm in {}:\n{}{}",
            dir.path().display(),
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        let conf = dir.path().join("slurm.conf");
        say(&format!(
            "the Slurm test started a single-node Slurm (SLURM_CONF={})",
            conf.display()
        ));
        Some(Cluster {
            own: Some((conf, dir)),
        })
    }

    /// A Slurm client command that talks to this cluster.
    fn command(&self, program: &str) -> Command {
        let mut command = Command::new(program);
        if let Some((conf, _)) = &self.own {
            command.env("SLURM_CONF", conf);
        }
        command.stdin(Stdio::null());
        command
    }

    fn logs(&self) -> String {
        match &self.own {
            Some((_, dir)) => tails(&dir.path().join("log")),
            None => String::new(),
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if let Some((_, dir)) = &self.own {
            let stopped = Command::new("bash")
                .arg(helper())
                .arg("stop")
                .arg(dir.path())
                .stdin(Stdio::null())
                .status();
            if !stopped.is_ok_and(|s| s.success()) {
                say(&format!(
                    "tests/slurm/cluster stop {} failed; its watchdog stops the daemons when this test exits",
                    dir.path().display()
                ));
            }
        }
    }
}

/// The jobs submitted, cancelled if the test fails before they have finished.
struct Jobs<'a> {
    cluster: &'a Cluster,
    ids: Vec<String>,
}

impl Drop for Jobs<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() && !self.ids.is_empty() {
            let _ = self
                .cluster
                .command("scancel")
                .args(&self.ids)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status();
        }
    }
}

/// The last lines of every file in a directory, for a failure's message.
fn tails(dir: &Path) -> String {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.sort();
    let mut text = String::new();
    for file in files {
        let body = std::fs::read_to_string(&file).unwrap_or_default();
        let lines: Vec<&str> = body.lines().collect();
        let tail = lines[lines.len().saturating_sub(15)..].join("\n");
        text.push_str(&format!("--- {}\n{tail}\n", file.display()));
    }
    text
}

fn checked(command: &mut Command, what: &str) -> Output {
    let out = command
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot run it: {e}"));
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A job script of docs/SIMULATION.md: the ```sh block after the first mention of the file's
/// name in backquotes (whose paragraph ends with a colon).
fn documented_script(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/SIMULATION.md");
    let doc = std::fs::read_to_string(&path).expect("docs/SIMULATION.md");
    let named = doc
        .find(&format!("`{name}`"))
        .and_then(|at| doc[at..].find(":\n\n```sh\n").map(|end| at + end))
        .unwrap_or_else(|| {
            panic!(
                "docs/SIMULATION.md names no `{name}` before a ```sh block: this test runs the documented job scripts"
            )
        });
    let body = &doc[named + ":\n\n```sh\n".len()..];
    let script = &body[..body.find("```").expect("the block ends")];
    assert!(
        script.starts_with("#!"),
        "docs/SIMULATION.md's {name} does not start with a #! line, which sbatch needs"
    );
    script.to_string()
}

/// A job id from `sbatch --parsable` ("ID" or "ID;CLUSTER").
fn job_id(out: &Output) -> String {
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    assert!(
        !id.is_empty() && id.bytes().all(|b| b.is_ascii_digit()),
        "sbatch --parsable printed {text:?}, not a job id"
    );
    id
}

/// `scontrol show job -o ID`: one map of fields per job (per task for an array).
fn job_records(cluster: &Cluster, id: &str) -> Vec<std::collections::HashMap<String, String>> {
    let out = checked(
        cluster.command("scontrol").args(["show", "job", "-o", id]),
        &format!("scontrol show job -o {id}"),
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|line| {
            line.split_whitespace()
                .filter_map(|f| f.split_once('='))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

#[test]
fn the_documented_slurm_array_merges_to_a_single_run() {
    if std::env::var("AMEND_SLURM").as_deref() == Ok("0") {
        say("the Slurm test is skipped: AMEND_SLURM=0");
        return;
    }
    let Some(cluster) = Cluster::get() else {
        return;
    };
    let started = Instant::now();

    // The work directory is where the jobs run (--chdir): under the target directory, which
    // a cluster's nodes share with the submitting machine more often than /tmp.
    let work = tempfile::Builder::new()
        .prefix("slurm-")
        .tempdir_in(env!("CARGO_TARGET_TMPDIR"))
        .expect("a work directory");
    let work = work.path();
    std::fs::create_dir_all(work.join("experiments")).unwrap();
    std::fs::create_dir_all(work.join("logs")).unwrap();
    std::fs::write(work.join("experiments/big.toml"), CONFIG).unwrap();
    for name in ["tune.sbatch", "shards.sbatch"] {
        let script = documented_script(name);
        assert!(
            script.contains("experiments/big.toml") && script.contains("results/big"),
            "docs/SIMULATION.md's {name} no longer uses experiments/big.toml and results/big, which this test provides"
        );
        std::fs::write(work.join(name), script).unwrap();
    }
    let amend = Path::new(env!("CARGO_BIN_EXE_amend"));

    // The single run to compare with, meanwhile, outside Slurm.
    let single_log = std::fs::File::create(work.join("logs/single.out")).unwrap();
    let mut single = Command::new(amend)
        .args(["sim", "--config", "experiments/big.toml", "--out", "single"])
        .current_dir(work)
        .stdin(Stdio::null())
        .stdout(single_log.try_clone().unwrap())
        .stderr(single_log)
        .spawn()
        .expect("amend sim starts");

    // The documented submission, with what a 2-core node and a test need given on the
    // command line (which takes precedence over the scripts' #SBATCH lines): one core per
    // job, a short time limit, the work directory, logs, and `amend` on PATH (sbatch passes
    // the environment on).
    let path = format!(
        "{}:{}",
        amend.parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let sbatch = |args: &[&str], script: &str, output: &str| {
        let out = checked(
            cluster
                .command("sbatch")
                .args(["--parsable", "--export=ALL", "--cpus-per-task=1"])
                .args(["--time=00:05:00", "--job-name=amend-slurm-test"])
                .arg(format!("--chdir={}", work.display()))
                .arg(format!(
                    "--output={}",
                    work.join("logs").join(output).display()
                ))
                .args(args)
                .arg(work.join(script))
                .env("PATH", &path),
            &format!("sbatch {script}"),
        );
        job_id(&out)
    };
    let mut jobs = Jobs {
        cluster: &cluster,
        ids: Vec::new(),
    };
    let tune = sbatch(&[], "tune.sbatch", "tune-%j.out");
    jobs.ids.push(tune.clone());
    let array = sbatch(
        &[
            &format!("--dependency=afterok:{tune}"),
            &format!("--array=1-{SHARDS}"),
        ],
        "shards.sbatch",
        "shard-%A_%a.out",
    );
    jobs.ids.push(array.clone());

    // Wait until neither job is queued or running.
    let failure = |what: &str| {
        format!(
            "{what}\njob logs:\n{}{}",
            tails(&work.join("logs")),
            cluster.logs()
        )
    };
    let deadline = Instant::now() + JOBS_TIMEOUT;
    loop {
        let out = cluster
            .command("squeue")
            .args(["-h", "-j", &format!("{tune},{array}"), "-o", "%i %T %r"])
            .output()
            .expect("squeue runs");
        let queue = String::from_utf8_lossy(&out.stdout).trim().to_string();
        if out.status.success() && queue.is_empty() {
            break;
        }
        assert!(
            !queue.contains("DependencyNeverSatisfied"),
            "{}",
            failure(&format!(
                "the shards can never start: the tuning job failed\n{queue}"
            ))
        );
        assert!(
            Instant::now() < deadline,
            "{}",
            failure(&format!(
                "the jobs did not finish in {JOBS_TIMEOUT:?}; squeue says:\n{queue}{}",
                String::from_utf8_lossy(&out.stderr)
            ))
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    let waited = started.elapsed();

    // Every job completed, and no shard started before the tuning had ended (afterok).
    let tuned = job_records(&cluster, &tune);
    let shards = job_records(&cluster, &array);
    assert_eq!(tuned.len(), 1, "scontrol show job {tune}: {tuned:?}");
    assert_eq!(
        shards.len(),
        SHARDS,
        "scontrol show job {array}: {shards:?}"
    );
    for job in tuned.iter().chain(&shards) {
        assert_eq!(
            job.get("JobState").map(String::as_str),
            Some("COMPLETED"),
            "{}",
            failure(&format!("a job did not complete: {job:?}"))
        );
    }
    let tune_end = &tuned[0]["EndTime"];
    for shard in &shards {
        // ISO 8601 times of one clock compare as strings.
        assert!(
            shard["StartTime"] >= *tune_end,
            "shard task {} started at {} before the tuning job ended at {tune_end}",
            shard["ArrayTaskId"],
            shard["StartTime"]
        );
    }
    jobs.ids.clear();

    // The shards took the tuning job's tuning and did not tune again.
    let big = work.join("results/big");
    assert!(big.join("tuning/tuning.json").is_file());
    for i in 1..=SHARDS {
        let summary: serde_json::Value =
            serde_json::from_slice(&read(&big.join(format!("shard-{i}/summary.json")))).unwrap();
        assert_eq!(
            summary["tuning_stats"]["runs"], 0,
            "shard {i} tuned again: {summary}"
        );
        assert!(summary["evaluation_stats"]["runs"].as_u64().unwrap() > 0);
    }

    // Merged as documented, into results/big.
    let shard_dirs: Vec<String> = (1..=SHARDS)
        .map(|i| format!("results/big/shard-{i}"))
        .collect();
    checked(
        Command::new(amend)
            .args(["sim", "merge", "--out", "results/big"])
            .args(&shard_dirs)
            .current_dir(work),
        "amend sim merge",
    );
    let status = single.wait().expect("amend sim runs");
    assert!(
        status.success(),
        "the single run failed:\n{}",
        String::from_utf8_lossy(&read(&work.join("logs/single.out")))
    );

    let single = work.join("single");
    for file in ["results.csv", "tuning.json", "config.toml", "shard.json"] {
        let (merged, whole) = (read(&big.join(file)), read(&single.join(file)));
        if merged != whole {
            let (m, w) = (
                String::from_utf8_lossy(&merged),
                String::from_utf8_lossy(&whole),
            );
            let line = m
                .lines()
                .zip(w.lines())
                .position(|(a, b)| a != b)
                .map_or(m.lines().count().min(w.lines().count()), |i| i);
            panic!(
                "the merged {file} differs from the single run's ({} and {} bytes), first at line {}:\nmerged: {:?}\nsingle: {:?}",
                merged.len(),
                whole.len(),
                line + 1,
                m.lines().nth(line),
                w.lines().nth(line)
            );
        }
    }
    let rows = read(&single.join("results.csv"))
        .iter()
        .filter(|&&b| b == b'\n')
        .count();
    assert!(rows > 1, "the single run wrote no results");
    say(&format!(
        "the Slurm test: tuning job {tune} and shard array {array} ({SHARDS} tasks) finished in {:.1} s; \
         their merge equals a single run byte for byte ({rows} lines of results.csv)",
        waited.as_secs_f64()
    ));
}
