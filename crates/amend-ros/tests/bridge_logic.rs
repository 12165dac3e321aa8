//! The bridge's logic on a simulated arm in simulated time, without ROS: the arm integrates
//! the bridge's velocity commands at 100 Hz; a person pushes it (it then ignores commands and
//! reports a torque) and lets go. Checks what a real arm relies on: nothing is commanded before
//! a valid state or from a refused one, every command is within the speed limits, a push is
//! learned from and the plan changes, a stale state stops the arm and fresh ones resume it,
//! and the run ends at the goal.

use amend_ros::bridge::{Bridge, Event, Output};
use amend_ros::messages::{sensor_msgs::JointState, std_msgs::Header};
use amend_ros::safety::read_joint_state;
use amend_ros::teacher::Teacher;
use amend_ros::{BridgeConfig, safety::Limits};
use roslibrust::codegen::integral_types::Time;

const DT: f64 = 0.01;

fn message(names: &[String], q: &[f64], t: f64) -> JointState {
    JointState {
        header: Header {
            seq: 0,
            stamp: Time {
                secs: t.floor() as i32,
                nsecs: ((t - t.floor()) * 1e9) as i32,
            },
            frame_id: String::new(),
        },
        name: names.to_vec(),
        position: q.to_vec(),
        velocity: vec![],
        effort: vec![],
    }
}

struct World {
    bridge: Bridge,
    names: Vec<String>,
    limits: Limits,
    q: Vec<f64>,
    t: f64,
    events: Vec<Event>,
    /// While pushed: where the person moves the arm to (the arm ignores commands).
    push: Option<Vec<f64>>,
    /// Whether joint states are published.
    publishing: bool,
    /// What the bridge published.
    outputs: Vec<Output>,
}

impl World {
    /// One control period: the arm publishes, the bridge commands, the arm moves.
    fn step(&mut self) -> Option<Vec<f64>> {
        self.t += DT;
        if self.publishing {
            let m = message(&self.names, &self.q, self.t);
            let reading = read_joint_state(&m, &self.names, self.t, 0.5);
            self.bridge.on_joint_state(self.t, reading);
            let torque = if self.push.is_some() { 10.0 } else { 0.0 };
            self.bridge.on_torques(vec![torque; self.q.len()]);
        }
        let command = self.bridge.tick(self.t);
        if let Some(v) = &command {
            for (j, (x, s)) in v.iter().zip(self.limits.speeds()).enumerate() {
                assert!(
                    x.abs() <= s * (1.0 + 1e-12),
                    "joint {j} commanded {x} > {s}"
                );
            }
        }
        match (&self.push, &command) {
            (Some(target), _) => {
                // The person moves the arm at 0.5 rad/s towards where they want it.
                for (q, goal) in self.q.iter_mut().zip(target) {
                    *q += (goal - *q).clamp(-0.5 * DT, 0.5 * DT);
                }
            }
            (None, Some(v)) => {
                for (q, x) in self.q.iter_mut().zip(v) {
                    *q += x * DT;
                }
            }
            (None, None) => {}
        }
        if let Some(lesson) = self.bridge.take_lesson() {
            let mut teacher = lesson.teacher;
            let outcome = teacher
                .correct(lesson.waypoint, lesson.q)
                .map_err(|e| e.to_string());
            self.bridge.learned(self.t, teacher, outcome);
        }
        self.events.extend(self.bridge.drain_events());
        self.outputs.extend(self.bridge.drain_outputs());
        command
    }

    /// Steps for `seconds` of simulated time.
    fn run_for(&mut self, seconds: f64) {
        for _ in 0..(seconds / DT) as usize {
            self.step();
        }
    }

    /// Steps until an event matches, at most `seconds` of simulated time; returns it.
    fn until(&mut self, seconds: f64, what: impl Fn(&Event) -> bool) -> Event {
        let start = self.events.len();
        for _ in 0..(seconds / DT) as usize {
            self.step();
            if let Some(e) = self.events[start..].iter().find(|e| what(e)) {
                return e.clone();
            }
        }
        panic!(
            "no such event in {seconds} s; events: {:?}",
            &self.events[start..]
        );
    }
}

#[test]
fn a_simulated_arm_is_taught_by_a_push() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = BridgeConfig::default();
    config.arm.duration = 6.0;
    config.arm.runs = 1;
    config.control.pause = 0.5;
    config.log.db = dir.path().join("logic.sqlite").display().to_string();
    let teacher = Teacher::new(&config).expect("the bridge's task loads");
    let names = config.arm.joint_names.clone();
    let limits = Limits::new(teacher.robot(), &config.safety);
    let first_plan = amend_ros::teacher::rows(teacher.plan());
    let mut q = teacher.start().to_vec();
    q[1] += 0.05;
    let mut world = World {
        bridge: Bridge::new(config, teacher),
        names,
        limits,
        q,
        t: 1000.0,
        events: Vec::new(),
        push: None,
        publishing: false,
        outputs: Vec::new(),
    };

    // Nothing is commanded before a state, nor from a refused one.
    for _ in 0..50 {
        assert_eq!(world.step(), None);
    }
    world.publishing = true;
    let mut bad = world.q.clone();
    bad[2] = f64::NAN;
    let m = message(&world.names, &bad, world.t);
    let refusal = read_joint_state(&m, &world.names, world.t, 0.5);
    world.bridge.on_joint_state(world.t, refusal);
    assert_eq!(world.bridge.tick(world.t), None);
    assert!(matches!(
        world.bridge.drain_events().as_slice(),
        [Event::Refused { kind, .. }] if kind == "position"
    ));

    // The arm is brought to the start, then executes.
    world.until(10.0, |e| matches!(e, Event::Executing { run: 1, .. }));
    world.run_for(1.0);

    // A push on joints 2 and 4, held, let go: yielded to, then learned from.
    let mut target = world.q.clone();
    target[1] -= 0.2;
    target[3] += 0.15;
    world.push = Some(target.clone());
    let began = world.until(1.0, |e| matches!(e, Event::PushBegan { .. }));
    let Event::PushBegan { waypoint, .. } = began else {
        unreachable!()
    };
    assert!(
        (2..=5).contains(&waypoint),
        "pushed 1 s into 6: waypoint {waypoint}"
    );
    world.run_for(1.0);
    let held = world.q.clone();
    assert!(
        held.iter().zip(&target).all(|(a, b)| (a - b).abs() < 1e-9),
        "the arm yielded"
    );
    world.push = None;
    let learned = world.until(3.0, |e| matches!(e, Event::Learned(_)));
    let Event::Learned(learned) = learned else {
        unreachable!()
    };
    assert_eq!(learned.waypoint, waypoint);
    assert!(
        learned
            .q
            .iter()
            .zip(&held)
            .all(|(a, b)| (a - b).abs() < 1e-9)
    );
    assert!(
        learned.weights.iter().any(|w| w.abs() > 1e-6),
        "nothing learned"
    );
    let moved = learned
        .plan
        .iter()
        .zip(&first_plan)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    assert!(moved > 1e-3, "the plan did not change");

    // States stop: the arm is stopped; they come back: it continues.
    world.run_for(0.5);
    world.publishing = false;
    let mut zeros = 0;
    for _ in 0..80 {
        if let Some(v) = world.step()
            && v.iter().all(|x| *x == 0.0)
        {
            zeros += 1;
        }
    }
    assert!(zeros >= 20, "the arm was not stopped on stale states");
    assert!(
        world
            .events
            .iter()
            .any(|e| matches!(e, Event::Stale { .. }))
    );
    world.publishing = true;
    world.until(1.0, |e| matches!(e, Event::Resumed));

    // The arm continues on the new plan to its goal: it passes by every later waypoint of it
    // once the gap to the plan has closed (over the blend, here at most 1.3 s: from eight
    // waypoints, 2.4 s, on).
    let mut path = Vec::new();
    let start = world.events.len();
    while !world.events[start..]
        .iter()
        .any(|e| matches!(e, Event::AtGoal { run: 1 }))
    {
        assert!(path.len() < 3000, "the run did not reach its goal in 30 s");
        world.step();
        path.push(world.q.clone());
    }
    let last = learned.plan.len() - 1;
    for (k, row) in learned.plan.iter().enumerate().skip(waypoint + 8) {
        let nearest = path
            .iter()
            .map(|q| {
                q.iter()
                    .zip(row)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < 0.02,
            "the arm passed {nearest} rad from waypoint {k} of the new plan"
        );
    }
    let goal = &learned.plan[last];
    assert!(world.q.iter().zip(goal).all(|(a, b)| (a - b).abs() < 0.02));
    world.until(2.0, |e| matches!(e, Event::Finished { corrections: 1 }));
    assert!(world.bridge.finished());
}

#[test]
fn a_trajectory_controller_is_sent_the_approach_the_plan_and_a_hold() {
    let mut config = BridgeConfig::default();
    config.arm.duration = 6.0;
    config.topics.joint_velocity = String::new();
    config.log.db = String::new();
    let teacher = Teacher::new(&config).expect("the bridge's task loads");
    let names = config.arm.joint_names.clone();
    let limits = Limits::new(teacher.robot(), &config.safety);
    let mut q = teacher.start().to_vec();
    q[1] += 0.05;
    let start = teacher.start().to_vec();
    let mut world = World {
        bridge: Bridge::new(config, teacher),
        names,
        limits,
        q: q.clone(),
        t: 1000.0,
        events: Vec::new(),
        push: None,
        publishing: true,
        outputs: Vec::new(),
    };
    world.until(10.0, |e| matches!(e, Event::Executing { run: 1, .. }));
    let trajectories: Vec<&Output> = world
        .outputs
        .iter()
        .filter(|o| matches!(o, Output::Trajectory { .. }))
        .collect();
    // The approach: from where the arm was to the start; then the plan from the start on.
    let Output::Trajectory { points, times } = trajectories[0] else {
        unreachable!()
    };
    assert_eq!(points.len(), 2);
    assert!(points[0].iter().zip(&q).all(|(a, b)| (a - b).abs() < 0.02));
    assert!(
        points[1]
            .iter()
            .zip(&start)
            .all(|(a, b)| (a - b).abs() < 1e-12)
    );
    assert!(times[1] > 0.0);
    let Output::Trajectory { points, times } = trajectories[1] else {
        unreachable!()
    };
    assert!(points.len() > 10 && times.windows(2).all(|t| t[1] > t[0]));
    assert!(!world.outputs.iter().any(|o| matches!(o, Output::Hold)));
    // A push: the controller is told to hold.
    world.run_for(1.0);
    let mut target = world.q.clone();
    target[1] -= 0.2;
    world.push = Some(target);
    world.until(1.0, |e| matches!(e, Event::PushBegan { .. }));
    assert!(matches!(world.outputs.last(), Some(Output::Hold)));
}

#[test]
fn a_participant_label_is_refused_twice_in_one_database() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = BridgeConfig::default();
    config.log.db = dir.path().join("twice.sqlite").display().to_string();
    config.log.participant = "R1".into();
    Teacher::new(&config).expect("the first session");
    let err = Teacher::new(&config).unwrap_err().to_string();
    assert!(
        err.contains("\"R1\" has a session") && err.contains("--participant"),
        "{err}"
    );
}
