//! `amend-bench studio`: the studio under load. A server of its own on loopback, N simulated
//! participants at once for S seconds, then the latencies, the errors and the events lost.

mod api;
mod audit;
mod cpu;
mod latency;
mod participant;

use std::net::{Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use amend_studio::{App, Protocol, StudioConfig};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use amend_sim::machine::Machine;
use api::Api;
use audit::{Audit, Events};
use latency::{Latency, split_by_overlap};
use participant::{Counters, Kind, Log, Request, Setup};

/// The goal, on a 2-core machine at 50 sessions for 60 s.
const GOAL_DRAG_P99_MS: f64 = 50.0;
const GOAL_CORRECT_P99_MS: f64 = 250.0;
/// Participants arrive this far apart (or closer, to arrive within the run's first quarter).
const ARRIVAL_SPACING: Duration = Duration::from_millis(20);
/// Error messages shown (all errors are counted).
const MESSAGES_SHOWN: usize = 5;

/// Load the studio: N simulated participants at once on a server of its own, for S seconds.
///
/// Starts a studio server on 127.0.0.1 (an ephemeral port; a temporary SQLite database unless
/// --db; the exploration scene study-wide and the paper's protocol) and N participants, 20 ms
/// apart, each in an exploration session of its own, as the page drives one: the start
/// screen's list of sessions, a new session, then gestures until the time is up. A gesture
/// picks a waypoint and drags its cup from the plan toward a point up to 12 cm away (Shift's
/// vertical drag one time in three; one gesture in seven moves a joint as the sliders do) at
/// 30 Hz for 1 to 3 s, then commits the correction. The norm changes now and then (adaptive
/// among them); half the adaptive corrections ask "which one did you mean?", answered at once.
/// Like the page, a participant has one drag or correction in flight at a time (it skips a
/// frame whose predecessor is still in flight) and posts each latency it measured to
/// /timings without waiting; unlike a person, it does not pause for the 2.2 s animation
/// after a correction, so it drags more than anyone could.
///
/// Reports the latency of every kind of request as the client saw it (sent to the answer's
/// last byte; p50, p99, max), the drags that overlapped another session's correction apart
/// from the rest (one session's replan should not stall another's drag), the server's own
/// times, errors (non-2xx answers and transport failures, with the first messages) and lost
/// events: after the server has stopped, the database is opened and every session, preview,
/// correction, answer and timing the server acknowledged is looked up; lost counts those
/// missing. The run stops by itself: no request starts after S seconds, and one in flight
/// gives up after 30 s.
///
/// The goal on a 2-core machine: 50 sessions for 60 s with no error, nothing lost, drag p99
/// <= 50 ms and correct p99 <= 250 ms (docs/PERFORMANCE.md, "Studio under load"). The client
/// runs in this process, on one thread, sharing the machine with the server. Run it on a
/// release build.
///
/// Examples:
///   amend-bench studio                                  # 50 sessions for 60 s
///   amend-bench studio --sessions 10 --seconds 20 --json
///   amend-bench studio --db load.sqlite                 # keep the database to look at
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// Simulated participants, each in a session of its own, at once.
    #[arg(long, value_name = "N", default_value_t = 50,
          value_parser = clap::value_parser!(u32).range(1..=1000))]
    sessions: u32,

    /// How long they work, in seconds.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 60.0,
        allow_negative_numbers = true
    )]
    seconds: f64,

    /// The database to write (created if absent; an existing one gains N exploration
    /// sessions). Default: a temporary file, removed afterwards.
    #[arg(long, value_name = "FILE")]
    db: Option<PathBuf>,

    /// Seeds the participants' choices (waypoints, motions, norms, answers).
    #[arg(long, default_value_t = 1)]
    seed: u64,

    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Every request of one kind, and the drags' split by overlap.
#[derive(Serialize)]
struct Requests {
    list: Latency,
    create: Latency,
    drag: Latency,
    correct: Latency,
    answer: Latency,
    reload: Latency,
    timings: Latency,
}

/// What the server reported of its own time.
#[derive(Serialize)]
struct ServerTimes {
    /// A drag's `server_ms.total`: IK, extrapolation and the database write.
    drag: Latency,
    /// The same, of the drags in flight while another session's correction was.
    drag_during_other_correct: Latency,
    /// A correction's `plan_ms`: the replan.
    plan: Latency,
}

#[derive(Serialize)]
struct Goal {
    drag_p99_ms: f64,
    correct_p99_ms: f64,
    /// No error, nothing lost, and both p99 within their bounds (in this run, whatever its
    /// size: the goal is stated at 50 sessions for 60 s).
    met: bool,
}

#[derive(Serialize)]
struct Report {
    benchmark: &'static str,
    machine: Machine,
    sessions: u32,
    seconds: f64,
    seed: u64,
    /// From the first participant's arrival to the last answer.
    elapsed_seconds: f64,
    /// How busy the machine was while the participants worked (Linux).
    cpu: Option<cpu::Busy>,
    /// The database, when --db names it.
    db: Option<PathBuf>,
    requests: Requests,
    /// The drags that were in flight while a correction of another session was.
    drag_during_other_correct: Latency,
    /// The other drags.
    drag_otherwise: Latency,
    /// Drags answered per session per second (a participant aims at 30; a frame whose
    /// predecessor is still in flight is skipped).
    drags_per_second_per_session: f64,
    server_ms: ServerTimes,
    errors: usize,
    error_messages: Vec<String>,
    acknowledged: Events,
    lost: usize,
    lost_by_kind: Events,
    goal: Goal,
}

/// Runs the benchmark.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(
        args.seconds.is_finite() && args.seconds > 0.0 && args.seconds <= 86_400.0,
        "--seconds is {}, expected a positive number of seconds (at most a day)",
        args.seconds
    );
    let db = Database::new(args.db.clone());
    let app = App::new(StudioConfig {
        protocol: Protocol::paper(),
        protocol_dir: None,
        explore_scene: None,
        db: db.path().to_path_buf(),
    })?;

    let server = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("studio")
        .build()
        .context("cannot start the server's runtime")?;
    let listener = server
        .block_on(tokio::net::TcpListener::bind((Ipv4Addr::LOCALHOST, 0)))
        .context("cannot listen on 127.0.0.1")?;
    let address = listener.local_addr()?;
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let serving = server.spawn(amend_studio::serve(listener, app, async {
        let _ = stopped.await;
    }));

    let client = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start the client's runtime")?;
    let before = cpu::sample();
    let logs = client.block_on(crowd(address, &args))?;
    let busy = before.zip(cpu::sample()).map(|(a, b)| cpu::between(&a, &b));
    // The client's connections close with its runtime; the server then stops, and the
    // database is closed before it is checked.
    drop(client);
    let _ = stop.send(());
    server
        .block_on(serving)
        .context("the studio server stopped")??;
    drop(server);

    let acknowledged: Vec<_> = logs.iter().filter_map(|l| l.acknowledged.clone()).collect();
    let audit = audit::check(db.path(), &acknowledged)?;
    let report = report(&args, logs, audit, busy);
    if args.json {
        return crate::print_all(&serde_json::to_string_pretty(&report)?);
    }
    crate::print_all(&text(&report))
}

/// All the participants, with a progress bar; their logs once every one has finished.
async fn crowd(address: SocketAddr, args: &Args) -> Result<Vec<Log>> {
    let origin = Instant::now();
    let api = Api::new(address, origin)?;
    let deadline = origin + Duration::from_secs_f64(args.seconds);
    let spacing = ARRIVAL_SPACING.min(Duration::from_secs_f64(
        args.seconds / 4.0 / f64::from(args.sessions),
    ));
    let counters = Arc::new(Counters::default());
    let mut participants = tokio::task::JoinSet::new();
    for index in 0..args.sessions as usize {
        let setup = Setup {
            index,
            seed: args.seed,
            arrival: origin + spacing * index as u32,
            deadline,
        };
        participants.spawn(participant::run(api.clone(), setup, Arc::clone(&counters)));
    }
    let bar = progress_bar(args.seconds);
    let mut ticks = tokio::time::interval(Duration::from_millis(250));
    let mut logs = Vec::new();
    while !participants.is_empty() {
        tokio::select! {
            done = participants.join_next() => {
                if let Some(log) = done {
                    logs.push(log.context("a simulated participant stopped")?);
                }
            }
            _ = ticks.tick() => {
                bar.set_position(origin.elapsed().as_secs().min(bar.length().unwrap_or(0)));
                bar.set_message(format!(
                    "{} drags, {} corrections, {} errors",
                    counters.drags.load(Ordering::Relaxed),
                    counters.corrections.load(Ordering::Relaxed),
                    counters.errors.load(Ordering::Relaxed),
                ));
            }
        }
    }
    bar.finish_and_clear();
    Ok(logs)
}

fn progress_bar(seconds: f64) -> ProgressBar {
    let bar = ProgressBar::new(seconds.ceil() as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>14} [{bar:36}] {pos}/{len} s  {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix("studio load");
    bar
}

fn report(args: &Args, logs: Vec<Log>, audit: Audit, busy: Option<cpu::Busy>) -> Report {
    let requests: Vec<Request> = logs
        .iter()
        .flat_map(|l| l.requests.iter().copied())
        .collect();
    let of = |kind: Kind| -> Vec<&Request> { requests.iter().filter(|r| r.kind == kind).collect() };
    let client = |r: &[&Request]| Latency::of(r.iter().map(|r| r.ms()).collect());
    let server = |r: &[&Request]| Latency::of(r.iter().filter_map(|r| r.server_ms).collect());
    let latency = |kind: Kind| client(&of(kind));
    let (during, otherwise) = split_by_overlap(&of(Kind::Drag), &of(Kind::Correct));
    let mut messages: Vec<&(f64, String)> = logs.iter().flat_map(|l| &l.messages).collect();
    messages.sort_by(|a, b| a.0.total_cmp(&b.0));
    let errors = logs.iter().map(|l| l.errors).sum();
    let drag = latency(Kind::Drag);
    let correct = latency(Kind::Correct);
    let lost = audit.lost.total();
    let within = |p99: Option<f64>, bound: f64| p99.is_some_and(|p| p <= bound);
    let elapsed = requests.iter().map(|r| r.end).fold(0.0, f64::max);
    Report {
        benchmark: "studio",
        machine: Machine::this(),
        sessions: args.sessions,
        seconds: args.seconds,
        seed: args.seed,
        elapsed_seconds: elapsed,
        cpu: busy,
        db: args.db.clone(),
        requests: Requests {
            list: latency(Kind::List),
            create: latency(Kind::Create),
            drag,
            correct,
            answer: latency(Kind::Answer),
            reload: latency(Kind::Reload),
            timings: latency(Kind::Timing),
        },
        drag_during_other_correct: client(&during),
        drag_otherwise: client(&otherwise),
        drags_per_second_per_session: drag.count as f64 / f64::from(args.sessions) / args.seconds,
        server_ms: ServerTimes {
            drag: server(&of(Kind::Drag)),
            drag_during_other_correct: server(&during),
            plan: server(&of(Kind::Correct)),
        },
        errors,
        error_messages: messages
            .iter()
            .take(MESSAGES_SHOWN)
            .map(|(at, m)| format!("at {at:.2} s: {m}"))
            .collect(),
        acknowledged: audit.acknowledged,
        lost,
        lost_by_kind: audit.lost,
        goal: Goal {
            drag_p99_ms: GOAL_DRAG_P99_MS,
            correct_p99_ms: GOAL_CORRECT_P99_MS,
            met: errors == 0
                && lost == 0
                && within(drag.p99_ms, GOAL_DRAG_P99_MS)
                && within(correct.p99_ms, GOAL_CORRECT_P99_MS),
        },
    }
}

fn text(r: &Report) -> String {
    let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
    let row = |name: &str, l: &Latency| {
        format!(
            "{name:<30} {:>8} {:>9} {:>9} {:>9}\n",
            l.count,
            ms(l.p50_ms),
            ms(l.p99_ms),
            ms(l.max_ms)
        )
    };
    let q = &r.requests;
    let mut text = format!(
        "{}\nstudio under load: {} sessions for {} s (seed {}), {:.1} s from the first arrival to the last answer\n",
        r.machine.line(),
        r.sessions,
        r.seconds,
        r.seed,
        r.elapsed_seconds
    );
    if let Some(c) = &r.cpu {
        text.push_str(&format!(
            "cores busy on average: {:.2} this process (server and client), {:.2} other processes, {:.2} stolen\n",
            c.this_process_cores, c.other_processes_cores, c.steal_cores
        ));
    }
    text.push_str(&format!(
        "\n{:<30} {:>8} {:>9} {:>9} {:>9}\n",
        "request (client side)", "count", "p50 ms", "p99 ms", "max ms"
    ));
    text.push_str(&row("drag", &q.drag));
    text.push_str(&row(
        "  during another's correct",
        &r.drag_during_other_correct,
    ));
    text.push_str(&row("  otherwise", &r.drag_otherwise));
    text.push_str(&row("correct", &q.correct));
    text.push_str(&row("answer (which did you mean?)", &q.answer));
    text.push_str(&row("timings", &q.timings));
    text.push_str(&row("create session", &q.create));
    text.push_str(&row("list sessions", &q.list));
    if q.reload.count > 0 {
        text.push_str(&row("reload session", &q.reload));
    }
    text.push_str(&format!(
        "\n{:<30} {:>8} {:>9} {:>9} {:>9}\n",
        "server's own time", "count", "p50 ms", "p99 ms", "max ms"
    ));
    text.push_str(&row("drag (IK, extrapolation, write)", &r.server_ms.drag));
    text.push_str(&row(
        "  during another's correct",
        &r.server_ms.drag_during_other_correct,
    ));
    text.push_str(&row("correct's replan", &r.server_ms.plan));
    text.push_str(&format!(
        "\ndrags answered per session per second: {:.1} (a participant aims at 30)\n",
        r.drags_per_second_per_session
    ));
    text.push_str(&format!("errors: {}\n", r.errors));
    for m in &r.error_messages {
        text.push_str(&format!("  {m}\n"));
    }
    let a = &r.acknowledged;
    text.push_str(&format!(
        "acknowledged: {} sessions, {} previews, {} corrections, {} answers, {} timings; lost: {}\n",
        a.sessions, a.previews, a.corrections, a.answers, a.timings, r.lost
    ));
    if r.lost > 0 {
        let l = &r.lost_by_kind;
        text.push_str(&format!(
            "  lost: {} sessions, {} previews, {} corrections, {} answers, {} timings\n",
            l.sessions, l.previews, l.corrections, l.answers, l.timings
        ));
    }
    text.push_str(&format!(
        "goal (stated for 50 sessions x 60 s on 2 cores: no error, none lost, drag p99 <= {} ms, correct p99 <= {} ms): {}\n",
        r.goal.drag_p99_ms,
        r.goal.correct_p99_ms,
        if r.goal.met { "met in this run" } else { "not met in this run" }
    ));
    if let Some(db) = &r.db {
        text.push_str(&format!("database: {}\n", db.display()));
    }
    text
}

/// The database file: the one --db names, or a temporary one removed when done.
struct Database {
    path: PathBuf,
    temporary: bool,
}

impl Database {
    fn new(named: Option<PathBuf>) -> Self {
        match named {
            Some(path) => Database {
                path,
                temporary: false,
            },
            None => {
                let path = std::env::temp_dir()
                    .join(format!("amend-bench-studio-{}.sqlite", std::process::id()));
                let database = Database {
                    path,
                    temporary: true,
                };
                database.remove();
                database
            }
        }
    }

    fn path(&self) -> &Path {
        &self.path
    }

    fn remove(&self) {
        for suffix in ["", "-wal", "-shm"] {
            let mut name = self.path.clone().into_os_string();
            name.push(suffix);
            let _ = std::fs::remove_file(name);
        }
    }
}

impl Drop for Database {
    fn drop(&mut self) {
        if self.temporary {
            self.remove();
        }
    }
}
