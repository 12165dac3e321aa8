//! One simulated participant: an exploration session driven the way the page drives it.
//!
//! The participant opens the start screen (the list of sessions), starts an exploration
//! session, then repeats a gesture until the run's deadline: pick an interior waypoint, drag
//! its cup from where the plan has it toward a point up to 12 cm away at 30 Hz for 1 to 3 s (a
//! horizontal drag, or with Shift a mostly vertical one; one gesture in seven moves a joint as
//! the sliders do instead), then commit the last drag's configuration as the correction. The
//! norm stays for a few gestures and then changes (the page's radio buttons, `adaptive` among
//! them); half of the adaptive corrections ask "which one did you mean?", and the participant
//! answers at once, as the server's phase then requires before anything else. Like the page,
//! it has one drag or correction in flight at a time (a frame whose predecessor is still in
//! flight is skipped) and posts each measured latency to `timings` without waiting for it.
//! Unlike a person it does not pause for the 2.2 s animation after a correction.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::de::IgnoredAny;
use serde_json::{Value, json};
use tokio::task::JoinSet;
use tokio::time::{Interval, MissedTickBehavior};

use super::api::{Api, DragAnswer, Timed, View};
use super::audit::SessionAcks;

/// A participant's drag rate, 30 Hz.
const FRAME: Duration = Duration::from_nanos(1_000_000_000 / 30);
/// How long a gesture's drag lasts, seconds (the hand's time: frames whose predecessor is
/// still in flight are skipped, not the motion slowed).
const GESTURE_SECONDS: std::ops::Range<f64> = 1.0..3.0;
/// How far a gesture takes the cup from the plan's waypoint, metres.
const REACH: std::ops::Range<f64> = 0.02..0.12;
/// A hand's tremor on every frame's target, metres either way.
const TREMOR: f64 = 0.0005;
/// The cup stays this far above the table top, metres.
const ABOVE_TABLE: f64 = 0.02;
/// How far a joint-slider gesture turns its joint, radians either way.
const TURN: f64 = 0.3;
/// Messages kept of a participant's errors (all are counted).
const MESSAGES_KEPT: usize = 5;

/// The kinds of request a participant makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    List,
    Create,
    Drag,
    Correct,
    Answer,
    Reload,
    Timing,
}

/// A request the server answered with success.
#[derive(Debug, Clone, Copy)]
pub struct Request {
    pub participant: usize,
    pub kind: Kind,
    /// Seconds since the run's origin.
    pub start: f64,
    pub end: f64,
    /// The server's own time for it: a drag's `server_ms.total`, a correction's `plan_ms`.
    pub server_ms: Option<f64>,
}

impl Request {
    pub fn ms(&self) -> f64 {
        (self.end - self.start) * 1e3
    }
}

/// Everything a participant saw.
#[derive(Debug, Default)]
pub struct Log {
    pub requests: Vec<Request>,
    /// Every failed request is counted; the first few are kept, with when they happened.
    pub errors: usize,
    pub messages: Vec<(f64, String)>,
    /// What the server acknowledged, for the check against the database afterwards.
    pub acknowledged: Option<SessionAcks>,
}

/// Running totals for the progress bar, shared by all participants.
#[derive(Debug, Default)]
pub struct Counters {
    pub drags: AtomicUsize,
    pub corrections: AtomicUsize,
    pub errors: AtomicUsize,
}

/// Who the participant is and when it acts.
pub struct Setup {
    pub index: usize,
    pub seed: u64,
    /// When it opens the page.
    pub arrival: Instant,
    /// When it stops starting requests.
    pub deadline: Instant,
}

/// Runs one participant to the deadline and returns what it saw.
pub async fn run(api: Api, setup: Setup, counters: Arc<Counters>) -> Log {
    let seed = setup.seed ^ (setup.index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let mut participant = Participant {
        rng: ChaCha8Rng::seed_from_u64(seed),
        index: setup.index,
        deadline: setup.deadline,
        api,
        counters,
        log: Log::default(),
        timings: JoinSet::new(),
        norm: None,
    };
    tokio::time::sleep_until(setup.arrival.into()).await;
    if let Some(view) = participant.open().await {
        let mut acks = SessionAcks::new(view.token.clone());
        participant.explore(view, &mut acks).await;
        while let Some(done) = participant.timings.join_next().await {
            participant.timing_done(done, &mut acks);
        }
        participant.log.acknowledged = Some(acks);
    }
    participant.log
}

struct Participant {
    rng: ChaCha8Rng,
    index: usize,
    deadline: Instant,
    api: Api,
    counters: Arc<Counters>,
    log: Log,
    /// The latencies posted to `timings`, not awaited (as the page does).
    timings: JoinSet<Timed<()>>,
    norm: Option<String>,
}

/// How a gesture moves its waypoint.
enum Motion {
    /// The cup, from `from` to `from + by` (horizontal, or with Shift mostly vertical), kept
    /// above `floor`.
    Cup {
        from: [f64; 3],
        by: [f64; 3],
        floor: f64,
    },
    /// One joint, as its slider does, within its limits.
    Joint {
        from: Vec<f64>,
        joint: usize,
        by: f64,
        limits: Option<[f64; 2]>,
    },
}

impl Motion {
    /// The drag's body `along` the way (0 to 1), with the hand's tremor.
    fn body(&self, along: f64, waypoint: usize, norm: &str, rng: &mut impl Rng) -> Value {
        match self {
            Motion::Cup { from, by, floor } => {
                let mut cup = [0.0; 3];
                for k in 0..3 {
                    cup[k] = from[k] + along * by[k] + rng.random_range(-TREMOR..TREMOR);
                }
                cup[2] = cup[2].max(*floor);
                json!({"waypoint": waypoint, "cup": cup, "norm": norm})
            }
            Motion::Joint {
                from,
                joint,
                by,
                limits,
            } => {
                let mut q = from.clone();
                q[*joint] += along * by;
                if let Some([lo, hi]) = limits {
                    q[*joint] = q[*joint].clamp(lo + 1e-6, hi - 1e-6);
                }
                json!({"waypoint": waypoint, "q": q, "norm": norm})
            }
        }
    }
}

/// 0 to 1 with zero speed at both ends, as a hand starts and stops.
fn ease(u: f64) -> f64 {
    u * u * (3.0 - 2.0 * u)
}

impl Participant {
    /// The request's answer if it succeeded (recorded as `kind`, with the server's own time
    /// for it), else None (the error recorded).
    fn record<T>(
        &mut self,
        kind: Kind,
        timed: Timed<T>,
        server_ms: impl FnOnce(&T) -> Option<f64>,
    ) -> Option<T> {
        match timed.outcome {
            Ok(value) => {
                self.log.requests.push(Request {
                    participant: self.index,
                    kind,
                    start: timed.start,
                    end: timed.end,
                    server_ms: server_ms(&value),
                });
                Some(value)
            }
            Err(e) => {
                self.failed(timed.start, e);
                None
            }
        }
    }

    fn failed(&mut self, at: f64, message: String) {
        self.log.errors += 1;
        self.counters.errors.fetch_add(1, Ordering::Relaxed);
        if self.log.messages.len() < MESSAGES_KEPT {
            self.log.messages.push((at, message));
        }
    }

    /// The start screen (the list of sessions), then a new exploration session.
    async fn open(&mut self) -> Option<View> {
        let list = self.api.get::<Vec<IgnoredAny>>("/api/sessions").await;
        self.record(Kind::List, list, |_| None);
        let body = json!({"mode": "explore"});
        let created = self.api.post::<View>("/api/sessions", &body).await;
        self.record(Kind::Create, created, |_| None)
    }

    /// Gestures and corrections until the deadline.
    async fn explore(&mut self, mut view: View, acks: &mut SessionAcks) {
        let mut frames = tokio::time::interval(FRAME);
        frames.set_missed_tick_behavior(MissedTickBehavior::Skip);
        while Instant::now() < self.deadline {
            let Some(norms) = view.norms.clone().filter(|n| !n.is_empty()) else {
                let at = self.api.now();
                self.failed(at, "the exploration view lists no norms".into());
                return;
            };
            if self.norm.is_none() || self.rng.random_bool(0.3) {
                self.norm = Some(norms[self.rng.random_range(0..norms.len())].clone());
            }
            let norm = self.norm.clone().unwrap_or_default();
            let Some(last) = self.gesture(&view, &norm, &mut frames, acks).await else {
                continue;
            };
            if Instant::now() >= self.deadline {
                return;
            }
            let next = match self.correct(&view, &last, &norm, acks).await {
                Some(next) => Some(next),
                // Whatever failed, carry on from the server's view of the session.
                None => self.reload(&acks.token).await,
            };
            match next {
                Some(next) => view = next,
                None => return,
            }
        }
    }

    /// One gesture's drags at 30 Hz; the last one answered, if any.
    async fn gesture(
        &mut self,
        view: &View,
        norm: &str,
        frames: &mut Interval,
        acks: &mut SessionAcks,
    ) -> Option<DragAnswer> {
        let waypoint = self.rng.random_range(1..view.plan.tips.len() - 1);
        let motion = self.motion(view, waypoint);
        let seconds = self.rng.random_range(GESTURE_SECONDS);
        let path = format!("/api/sessions/{}/drag", acks.token);
        let began = Instant::now();
        let mut last = None;
        loop {
            frames.tick().await;
            if Instant::now() >= self.deadline {
                break;
            }
            let done = (began.elapsed().as_secs_f64() / seconds).min(1.0);
            let body = motion.body(ease(done), waypoint, norm, &mut self.rng);
            let timed = self.api.post::<DragAnswer>(&path, &body).await;
            let ms = timed.ms();
            self.reap_timings(acks);
            if let Some(answer) = self.record(Kind::Drag, timed, |a| Some(a.server_ms.total)) {
                self.counters.drags.fetch_add(1, Ordering::Relaxed);
                acks.preview(answer.preview, answer.waypoint, view.iteration);
                self.post_timing(&acks.token, "drag", ms);
                last = Some(answer);
            }
            if done >= 1.0 {
                break;
            }
        }
        last
    }

    /// Where a gesture at `waypoint` takes it.
    fn motion(&mut self, view: &View, waypoint: usize) -> Motion {
        let joints = &view.scene.joints;
        if !joints.is_empty() && self.rng.random_bool(1.0 / 7.0) {
            let joint = self.rng.random_range(0..joints.len());
            return Motion::Joint {
                from: view.plan.waypoints[waypoint].clone(),
                joint,
                by: self.rng.random_range(-TURN..TURN),
                limits: joints[joint].limits,
            };
        }
        let reach = self.rng.random_range(REACH);
        let angle = self.rng.random_range(0.0..std::f64::consts::TAU);
        let by = if self.rng.random_bool(0.3) {
            // Shift: the vertical plane facing the camera, so mostly up or down.
            let up = if self.rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let side = 0.3 * reach;
            [side * angle.cos(), side * angle.sin(), up * reach]
        } else {
            [reach * angle.cos(), reach * angle.sin(), 0.0]
        };
        let floor = view
            .scene
            .boxes
            .iter()
            .find(|b| b.label == "table")
            .map_or(f64::NEG_INFINITY, |t| {
                t.centre[2] + t.half_extents[2] + ABOVE_TABLE
            });
        Motion::Cup {
            from: view.plan.tips[waypoint],
            by,
            floor,
        }
    }

    /// Commits the last drag as the correction, and answers the query it raises, if any. The
    /// session's view after it, or None if a request failed.
    async fn correct(
        &mut self,
        view: &View,
        last: &DragAnswer,
        norm: &str,
        acks: &mut SessionAcks,
    ) -> Option<View> {
        let mut body = json!({"waypoint": last.waypoint, "q": last.q, "norm": norm});
        if norm.starts_with("adaptive") && self.rng.random_bool(0.5) {
            body["ask"] = json!(true);
        }
        let path = format!("/api/sessions/{}/correct", acks.token);
        let timed = self.api.post::<View>(&path, &body).await;
        let (ms, end) = (timed.ms(), timed.end);
        let next = self.record(Kind::Correct, timed, |v| v.plan_ms)?;
        self.counters.corrections.fetch_add(1, Ordering::Relaxed);
        acks.correction(view.iteration, last.waypoint, &last.q, norm);
        self.post_timing(&acks.token, "commit", ms);
        match next.phase.as_str() {
            "correct" => Some(next),
            "ask" => self.answer(view.iteration, acks).await,
            other => {
                let message = format!(
                    "POST /api/sessions/{{token}}/correct: the session went to phase '{other}', expected 'correct' or 'ask'"
                );
                self.failed(end, message);
                None
            }
        }
    }

    /// "Which one did you mean?" about the correction made at `iteration`: either option.
    async fn answer(&mut self, iteration: usize, acks: &mut SessionAcks) -> Option<View> {
        let choice = u8::from(self.rng.random_bool(0.5));
        let path = format!("/api/sessions/{}/answer", acks.token);
        let timed = self
            .api
            .post::<View>(&path, &json!({"choice": choice}))
            .await;
        let end = timed.end;
        let next = self.record(Kind::Answer, timed, |_| None)?;
        acks.answer(iteration, choice);
        if next.phase == "correct" {
            return Some(next);
        }
        let message = format!(
            "POST /api/sessions/{{token}}/answer: the session went to phase '{}', expected 'correct'",
            next.phase
        );
        self.failed(end, message);
        None
    }

    /// The session as the server has it (after a failed correction or answer), if it takes
    /// corrections.
    async fn reload(&mut self, token: &str) -> Option<View> {
        let timed = self
            .api
            .get::<View>(&format!("/api/sessions/{token}"))
            .await;
        let end = timed.end;
        let view = self.record(Kind::Reload, timed, |_| None)?;
        if view.phase == "correct" {
            return Some(view);
        }
        let message = format!(
            "GET /api/sessions/{{token}}: phase '{}', expected 'correct'; the participant stops",
            view.phase
        );
        self.failed(end, message);
        None
    }

    /// Posts a latency to `timings` in the background, as the page does after drawing.
    fn post_timing(&mut self, token: &str, kind: &str, ms: f64) {
        let api = self.api.clone();
        let path = format!("/api/sessions/{token}/timings");
        let body = json!({"kind": kind, "ms": ms});
        self.timings
            .spawn(async move { api.post_empty(&path, &body).await });
    }

    /// Records the timing posts that have finished.
    fn reap_timings(&mut self, acks: &mut SessionAcks) {
        while let Some(done) = self.timings.try_join_next() {
            self.timing_done(done, acks);
        }
    }

    fn timing_done(
        &mut self,
        done: Result<Timed<()>, tokio::task::JoinError>,
        acks: &mut SessionAcks,
    ) {
        match done {
            Ok(timed) => {
                if self.record(Kind::Timing, timed, |_| None).is_some() {
                    acks.timings += 1;
                }
            }
            Err(e) => {
                let at = self.api.now();
                self.failed(at, format!("a timing post's task stopped: {e}"));
            }
        }
    }
}
