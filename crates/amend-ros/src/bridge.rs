//! The bridge's logic, free of ROS: joint states in, velocity commands and things to publish
//! out, one learning step per physical correction.
//!
//! Phases: wait for the first valid joint state (nothing is commanded before it); approach
//! the plan's start; settle there (the torques' bias at rest is measured); execute the plan;
//! when a push is detected, yield (command zero) until the person lets go; learn from where
//! they left the arm (the waypoint nearest in time to the push's start); continue on the new
//! plan from there; hold at the goal, return to the start and run again. A joint state older
//! than `safety.stale_after` stops the arm (zero velocity) until fresh ones come, and the arm
//! then continues from where it is.

use amend_robot::Robot;
use serde::Serialize;

use crate::config::BridgeConfig;
use crate::detect::{Detection, Detector, Reading};
use crate::motion::Motion;
use crate::safety::{JointReading, Limits, Refusal};
use crate::teacher::{Learned, Teacher};

/// How long the arm rests at the start before each run, measuring the torques' bias (s).
const SETTLE: f64 = 0.5;

/// The share of each joint's speed limit a plan is timed to use at most.
const SPEED_MARGIN: f64 = 0.9;

/// The share of each joint's speed limit the closing of a gap to the plan may use.
const GAP_SHARE: f64 = 0.5;

/// Something the bridge did or noticed, for the log (`amend ros` prints one line each, or
/// one JSON object with `--json`).
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "event", rename_all = "kebab-case")]
pub enum Event {
    /// The arm, its task and the first plan are ready.
    Ready {
        /// The learned features.
        features: Vec<String>,
        /// The interpretation.
        norm: String,
        /// The database session's id, if recording.
        session: Option<i64>,
    },
    /// Waiting for the master to answer.
    WaitingForMaster {
        /// Its URI.
        master: String,
        /// Why the last try failed.
        reason: String,
    },
    /// Registered with the master.
    Connected {
        /// Its URI.
        master: String,
    },
    /// The master stopped answering (connected peers still talk).
    MasterLost,
    /// The master answers again; `reregistered` if it had forgotten the bridge.
    MasterBack {
        /// Whether the bridge registered anew.
        reregistered: bool,
    },
    /// A command or output could not be sent (at most one line per second).
    SendFailed {
        /// Why.
        reason: String,
    },
    /// Stopped cleanly.
    Stopped {
        /// Corrections learned from.
        corrections: usize,
        /// Whether the arm had been commanded (and so was told to hold still).
        commanded: bool,
    },
    /// The first valid joint state: the bridge starts commanding.
    FirstState {
        /// The arm's configuration.
        q: Vec<f64>,
    },
    /// A joint state refused, and why: at once for the first of a kind, then at most one
    /// line per second while that kind goes on.
    Refused {
        /// The kind of fault (`names`, `position`, `stamp`, ...).
        kind: String,
        /// What is wrong with it.
        reason: String,
        /// Refusals since the last line.
        count: usize,
    },
    /// No valid joint state for too long: the arm is stopped.
    Stale {
        /// Seconds since the last valid one.
        seconds: f64,
    },
    /// Valid joint states again after a stop.
    Resumed,
    /// A run from the start began.
    Executing {
        /// The run (1 for the first).
        run: usize,
        /// Corrections learned from so far.
        corrections: usize,
    },
    /// A push began: the arm yields.
    PushBegan {
        /// The plan time when it began.
        plan_time: f64,
        /// The waypoint nearest that time.
        waypoint: usize,
    },
    /// The person let go.
    Released {
        /// The waypoint the correction is taken for.
        waypoint: usize,
        /// Where they left the arm.
        q: Vec<f64>,
    },
    /// A correction learned from, and the new plan.
    Learned(Learned),
    /// A push yielded to but not learned from.
    NotLearned {
        /// Why.
        reason: String,
    },
    /// The plan ran to its goal.
    AtGoal {
        /// The run.
        run: usize,
    },
    /// A command changed by the safety checks (at most once per phase).
    Limited {
        /// What was changed and why.
        reason: String,
    },
    /// A trajectory refused by the safety checks, not sent.
    TrajectoryRefused {
        /// Why.
        reason: String,
    },
    /// Every run is done; the arm holds.
    Finished {
        /// Corrections learned from.
        corrections: usize,
    },
}

/// Something to publish.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// The plan from plan time `from` on, for a trajectory controller: configurations (in the
    /// arm's branch) and their times from now.
    Trajectory {
        /// The points.
        points: Vec<Vec<f64>>,
        /// Their times from now, seconds.
        times: Vec<f64>,
    },
    /// The current plan (for RViz).
    Plan(Vec<Vec<f64>>),
    /// The extrapolated trajectory of the last correction (for RViz).
    Corrected(Vec<Vec<f64>>),
    /// The weights, with the features' names.
    Weights(Vec<String>, Vec<f64>),
    /// Stop and hold where the arm is (an empty trajectory, which trajectory controllers
    /// take as "stop").
    Hold,
}

/// A correction to learn from, handed to a worker with the teacher.
#[derive(Debug)]
pub struct Lesson {
    /// The learning state (the bridge gets it back with [`Bridge::learned`]).
    pub teacher: Teacher,
    /// The waypoint.
    pub waypoint: usize,
    /// Its configuration, in the planner's branch.
    pub q: Vec<f64>,
}

#[derive(Debug, Clone)]
enum Phase {
    Waiting,
    Approach(Motion),
    Settle { until: f64 },
    Execute(Motion),
    Pushed { motion: Motion, since: f64 },
    Learning { motion: Motion, waypoint: usize },
    Goal { until: f64 },
    Done,
}

#[derive(Debug, Clone)]
struct Last {
    time: f64,
    q: Vec<f64>,
    speed: f64,
}

/// The bridge's state.
#[derive(Debug)]
pub struct Bridge {
    config: BridgeConfig,
    limits: Limits,
    continuous: Vec<bool>,
    teacher: Option<Teacher>,
    plan: Vec<Vec<f64>>,
    start: Vec<f64>,
    phase: Phase,
    detector: Detector,
    last: Option<Last>,
    torque: Option<Vec<f64>>,
    bias: Vec<f64>,
    samples: Vec<Vec<f64>>,
    stale: bool,
    stale_at: f64,
    run: usize,
    refused: (usize, f64, &'static str),
    limited: bool,
    events: Vec<Event>,
    outputs: Vec<Output>,
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

impl Bridge {
    /// A bridge for `config`, learning with `teacher`.
    pub fn new(config: BridgeConfig, teacher: Teacher) -> Self {
        let limits = Limits::new(teacher.robot(), &config.safety);
        let continuous = limits.continuous();
        let plan = crate::teacher::rows(teacher.plan());
        let start = teacher.start().to_vec();
        let dof = start.len();
        let detector = Detector::new(config.detect.clone());
        let mut bridge = Self {
            config,
            limits,
            continuous,
            teacher: Some(teacher),
            plan,
            start,
            phase: Phase::Waiting,
            detector,
            last: None,
            torque: None,
            bias: vec![0.0; dof],
            samples: Vec::new(),
            stale: false,
            stale_at: 0.0,
            run: 0,
            refused: (0, f64::NEG_INFINITY, ""),
            limited: false,
            events: Vec::new(),
            outputs: Vec::new(),
        };
        bridge.publish_plan();
        bridge
    }

    /// The robot.
    pub fn robot(&self) -> Option<&std::sync::Arc<Robot>> {
        self.teacher.as_ref().map(|t| t.robot())
    }

    /// The teacher, unless a step has it.
    pub fn teacher(&self) -> Option<&Teacher> {
        self.teacher.as_ref()
    }

    /// The teacher, unless a step has it (for closing the session).
    pub fn teacher_mut(&mut self) -> Option<&mut Teacher> {
        self.teacher.as_mut()
    }

    /// Whether the bridge has commanded the arm (it does once a valid joint state came).
    pub fn has_commanded(&self) -> bool {
        self.last.is_some()
    }

    /// Whether every run is done.
    pub fn finished(&self) -> bool {
        matches!(self.phase, Phase::Done)
    }

    /// What happened since the last call.
    pub fn drain_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// What to publish since the last call.
    pub fn drain_outputs(&mut self) -> Vec<Output> {
        std::mem::take(&mut self.outputs)
    }

    /// Publishes the plan and the weights again (after reconnecting).
    pub fn republish(&mut self) {
        self.publish_plan();
    }

    fn publish_plan(&mut self) {
        self.outputs.push(Output::Plan(self.plan.clone()));
        if let Some(t) = &self.teacher {
            self.outputs.push(Output::Weights(
                t.feature_names().to_vec(),
                t.weights().to_vec(),
            ));
        }
    }

    /// A joint state checked by [`crate::safety::read_joint_state`] (`Ok`) or refused by it
    /// (`Err`), received at wall time `now`.
    pub fn on_joint_state(&mut self, now: f64, reading: Result<JointReading, Refusal>) {
        let reading = match reading {
            Ok(r) => r,
            Err(refusal) => {
                self.refused.0 += 1;
                if refusal.kind != self.refused.2 || now - self.refused.1 >= 1.0 {
                    self.events.push(Event::Refused {
                        kind: refusal.kind.to_string(),
                        reason: refusal.reason,
                        count: self.refused.0,
                    });
                    self.refused = (0, now, refusal.kind);
                }
                return;
            }
        };
        let speed = match (&reading.velocities, &self.last) {
            (Some(v), _) => v.iter().map(|x| x.abs()).fold(0.0, f64::max),
            (None, Some(last)) if now > last.time => {
                max_abs_diff(&reading.positions, &last.q) / (now - last.time)
            }
            _ => 0.0,
        };
        if self.last.is_none() {
            self.events.push(Event::FirstState {
                q: reading.positions.clone(),
            });
        }
        self.last = Some(Last {
            time: now,
            q: reading.positions,
            speed,
        });
    }

    /// Joint torques (N m), if the arm reports them.
    pub fn on_torques(&mut self, torques: Vec<f64>) {
        if torques.len() == self.bias.len() && torques.iter().all(|t| t.is_finite()) {
            if matches!(self.phase, Phase::Settle { .. }) {
                self.samples.push(torques.clone());
            }
            self.torque = Some(torques);
        }
    }

    fn torque_excess(&self) -> Option<f64> {
        self.torque.as_ref().map(|t| max_abs_diff(t, &self.bias))
    }

    /// The velocity to command at wall time `now` (rad/s, per joint), or None before the
    /// first valid joint state. A correction to learn from is handed out by
    /// [`Bridge::take_lesson`] after the tick that detects its release.
    pub fn tick(&mut self, now: f64) -> Option<Vec<f64>> {
        let last = self.last.clone()?;
        let dof = last.q.len();
        let zero = vec![0.0; dof];
        let age = now - last.time;
        if age > self.config.safety.stale_after {
            if !self.stale {
                self.stale = true;
                self.stale_at = last.time;
                self.events.push(Event::Stale { seconds: age });
                self.hold();
            }
            return Some(zero);
        }
        if self.stale {
            self.stale = false;
            self.events.push(Event::Resumed);
            self.reenter(now, &last.q);
        }
        let dt = 1.0 / self.config.control.rate;
        let raw = match self.phase.clone() {
            Phase::Waiting => {
                self.approach(now, &last.q);
                zero
            }
            Phase::Approach(m) => {
                let r = m.reference(now);
                if r.finished && max_abs_diff(&last.q, &r.q) < self.config.control.tolerance {
                    self.phase = Phase::Settle {
                        until: now + SETTLE,
                    };
                    self.samples.clear();
                }
                self.track(&r.q, &r.qdot, &last.q)
            }
            Phase::Settle { until } => {
                if now >= until {
                    self.settled(now, &last.q);
                }
                zero
            }
            Phase::Execute(m) => {
                let r = m.reference(now);
                let reading = Reading {
                    time: now,
                    deviation: max_abs_diff(&last.q, &r.q),
                    speed: last.speed,
                    torque: self.torque_excess(),
                };
                if let Detection::Began { since } = self.detector.update(reading) {
                    let plan_time = m.plan_time(since);
                    self.events.push(Event::PushBegan {
                        plan_time,
                        waypoint: m.waypoint_at(plan_time),
                    });
                    self.phase = Phase::Pushed {
                        motion: m,
                        since: plan_time,
                    };
                    self.hold();
                    zero
                } else if r.finished && max_abs_diff(&last.q, &r.q) < self.config.control.tolerance
                {
                    self.events.push(Event::AtGoal { run: self.run });
                    self.phase = Phase::Goal {
                        until: now + self.config.control.pause,
                    };
                    zero
                } else {
                    self.track(&r.q, &r.qdot, &last.q)
                }
            }
            Phase::Pushed { motion, since } => {
                let reading = Reading {
                    time: now,
                    deviation: f64::INFINITY,
                    speed: last.speed,
                    torque: self.torque_excess(),
                };
                if self.detector.update(reading) == Detection::Released {
                    self.released(now, motion, since, &last.q);
                }
                zero
            }
            Phase::Learning { .. } | Phase::Done => zero,
            Phase::Goal { until } => {
                if now >= until {
                    let runs = self.config.arm.runs;
                    if runs != 0 && self.run >= runs {
                        self.phase = Phase::Done;
                        let corrections = self.teacher.as_ref().map_or(0, Teacher::corrections);
                        self.events.push(Event::Finished { corrections });
                    } else {
                        self.approach(now, &last.q);
                    }
                }
                zero
            }
        };
        let (command, why) = self.limits.command(&last.q, &raw, dt);
        if let Some(reason) = why
            && !self.limited
        {
            self.limited = true;
            self.events.push(Event::Limited { reason });
        }
        Some(command)
    }

    /// Position feedback around the reference.
    fn track(&self, q_ref: &[f64], qdot_ref: &[f64], q: &[f64]) -> Vec<f64> {
        let k = self.config.control.gain;
        (0..q.len())
            .map(|j| qdot_ref[j] + k * (q_ref[j] - q[j]))
            .collect()
    }

    fn approach(&mut self, now: f64, q: &[f64]) {
        self.limited = false;
        let speed = self.config.control.approach_speed;
        let line = Motion::line(q, &self.start, speed, now, &self.continuous);
        if !self.config.topics.trajectory.is_empty() {
            let end = line.at_plan_time(f64::INFINITY);
            let time = line.plan_time(f64::INFINITY);
            self.outputs.push(Output::Trajectory {
                points: vec![q.to_vec(), end],
                times: vec![0.0, time],
            });
        }
        self.phase = Phase::Approach(line);
    }

    /// Tells a trajectory controller to stop where the arm is (the velocity stream stops
    /// the arm by itself, with zero commands).
    fn hold(&mut self) {
        if !self.config.topics.trajectory.is_empty() {
            self.outputs.push(Output::Hold);
        }
    }

    fn settled(&mut self, now: f64, q: &[f64]) {
        if !self.samples.is_empty() {
            let n = self.samples.len() as f64;
            self.bias = (0..self.bias.len())
                .map(|j| self.samples.iter().map(|s| s[j]).sum::<f64>() / n)
                .collect();
        }
        self.run += 1;
        let corrections = self.teacher.as_ref().map_or(0, Teacher::corrections);
        self.events.push(Event::Executing {
            run: self.run,
            corrections,
        });
        self.execute(now, 0.0, q);
    }

    /// Follows the current plan from plan time `entry`, the arm at `q`.
    fn execute(&mut self, now: f64, entry: f64, q: &[f64]) {
        self.limited = false;
        self.detector.reset();
        let mut motion = Motion::enter(
            self.plan.clone(),
            self.duration(),
            (now, entry),
            q,
            &self.continuous,
            self.config.control.blend,
        );
        motion.pace_gap(self.limits.speeds(), GAP_SHARE);
        if !self.config.topics.trajectory.is_empty() {
            self.send_trajectory(&motion, entry, q);
        }
        self.phase = Phase::Execute(motion);
    }

    /// How long the current plan takes: `arm.duration`, or longer if some segment would
    /// otherwise move a joint faster than 90% of its speed limit.
    fn duration(&self) -> f64 {
        let segments = (self.plan.len() - 1) as f64;
        let needed = self
            .plan
            .windows(2)
            .flat_map(|w| {
                (0..w[0].len()).map(move |j| (w[1][j] - w[0][j]).abs() / self.limits.speeds()[j])
            })
            .fold(0.0, f64::max)
            * segments
            / SPEED_MARGIN;
        self.config.arm.duration.max(needed)
    }

    /// The plan from `entry` on for a trajectory controller: the arm's configuration now,
    /// then every waypoint at least the motion's blend ahead (the gap closes over that),
    /// later if the gap needs more time at the speed limits.
    fn send_trajectory(&mut self, motion: &Motion, entry: f64, q: &[f64]) {
        let n = self.plan.len();
        let blend = motion.blend();
        let mut points = vec![q.to_vec()];
        let mut times = vec![0.0];
        for k in 0..n {
            let t = motion.time_of(k) - entry;
            if t >= blend {
                points.push(motion.at_plan_time(motion.time_of(k)));
                times.push(t);
            }
        }
        // The gap from the arm to the plan's first point must close within the speed limits:
        // later if need be (every later point as much later).
        if let (Some(first), Some(&t)) = (points.get(1), times.get(1)) {
            let needed = (0..q.len())
                .map(|j| (first[j] - q[j]).abs() / (self.limits.speeds()[j] * SPEED_MARGIN))
                .fold(0.0, f64::max);
            let shift = (needed - t).max(0.0);
            times.iter_mut().skip(1).for_each(|x| *x += shift);
        }
        let check = points
            .windows(2)
            .zip(times.windows(2))
            .try_for_each(|(p, t)| self.limits.check_trajectory(p, t[1] - t[0]));
        match check {
            Ok(()) => self.outputs.push(Output::Trajectory { points, times }),
            Err(reason) => self.events.push(Event::TrajectoryRefused { reason }),
        }
    }

    fn released(&mut self, now: f64, motion: Motion, since: f64, q: &[f64]) {
        let waypoint = motion.waypoint_at(since);
        self.events.push(Event::Released {
            waypoint,
            q: q.to_vec(),
        });
        let learning = self.teacher.as_ref().is_some_and(Teacher::learning);
        if learning {
            self.phase = Phase::Learning { motion, waypoint };
        } else {
            self.events.push(Event::NotLearned {
                reason: format!(
                    "learning.max_corrections ({}) reached; continuing the plan",
                    self.config.learning.max_corrections
                ),
            });
            self.execute(now, since, q);
        }
    }

    /// The correction to learn from, if one is waiting: the teacher goes with it (to a worker
    /// thread, the step may take a while; the arm holds meanwhile).
    pub fn take_lesson(&mut self) -> Option<Lesson> {
        let Phase::Learning { motion, waypoint } = &self.phase else {
            return None;
        };
        let q = motion.to_plan_branch(&self.last.as_ref()?.q);
        let waypoint = *waypoint;
        let teacher = self.teacher.take()?;
        Some(Lesson {
            teacher,
            waypoint,
            q,
        })
    }

    /// The lesson's outcome at wall time `now`: the teacher back, and on success the new plan,
    /// followed from the corrected waypoint's time; on failure the old plan, from there.
    pub fn learned(&mut self, now: f64, teacher: Teacher, outcome: Result<Learned, String>) {
        let Phase::Learning { waypoint, .. } = self.phase else {
            self.teacher = Some(teacher);
            return;
        };
        self.teacher = Some(teacher);
        match outcome {
            Ok(learned) => {
                self.plan = learned.plan.clone();
                self.outputs
                    .push(Output::Corrected(learned.corrected.clone()));
                self.publish_plan();
                self.events.push(Event::Learned(learned));
            }
            Err(reason) => self.events.push(Event::NotLearned { reason }),
        }
        let q = self
            .last
            .as_ref()
            .map_or_else(|| self.start.clone(), |l| l.q.clone());
        // The corrected waypoint's time on the (new) plan's own timing.
        let entry = self.duration() * waypoint as f64 / (self.plan.len() - 1) as f64;
        self.execute(now, entry, &q);
    }

    /// After a stop, continues what the arm was doing from where it is.
    fn reenter(&mut self, now: f64, q: &[f64]) {
        match self.phase.clone() {
            Phase::Approach(_) => self.approach(now, q),
            Phase::Execute(m) => {
                let s = m.plan_time(self.stale_at);
                self.execute(now, s, q);
            }
            Phase::Pushed { since, .. } => self.execute(now, since, q),
            _ => {}
        }
    }
}
