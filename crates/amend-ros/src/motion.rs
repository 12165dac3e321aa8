//! Where the arm should be at each instant: a plan played over time, entered from wherever the
//! arm is.
//!
//! A plan of n waypoints spans `duration` seconds, waypoint k at k duration / (n - 1), joint
//! positions linear in between. A motion enters the plan at some plan time from the arm's
//! configuration: the gap between the two closes linearly over `blend` seconds, so the arm
//! continues on a new plan from where a person left it. Continuous joints (JACO2's 1, 3, 5, 7)
//! report unwrapped angles; the plan is shifted by whole turns on those joints to the arm's
//! branch, and a configuration read from the arm is shifted back before it reaches the planner.

use std::f64::consts::TAU;

/// A plan being followed.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    waypoints: Vec<Vec<f64>>,
    duration: f64,
    entered_at: f64,
    entry: f64,
    gap: Vec<f64>,
    blend: f64,
    turns: Vec<f64>,
}

/// The commanded state at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// The plan time (seconds from the plan's start).
    pub plan_time: f64,
    /// The commanded configuration.
    pub q: Vec<f64>,
    /// Its velocity.
    pub qdot: Vec<f64>,
    /// Whether the plan is played to its end.
    pub finished: bool,
}

impl Motion {
    /// Follows `waypoints` (in the planner's branch) over `duration` seconds, entering at plan
    /// time `entry` at wall time `now` with the arm at `arm`. `continuous[j]` marks the joints
    /// without position limits.
    pub fn enter(
        waypoints: Vec<Vec<f64>>,
        duration: f64,
        (now, entry): (f64, f64),
        arm: &[f64],
        continuous: &[bool],
        blend: f64,
    ) -> Self {
        let mut motion = Self {
            waypoints,
            duration,
            entered_at: now,
            entry: entry.clamp(0.0, duration),
            gap: vec![0.0; arm.len()],
            blend,
            turns: vec![0.0; arm.len()],
        };
        let (at_entry, _) = motion.plan_at(motion.entry);
        for j in 0..arm.len() {
            if continuous[j] {
                motion.turns[j] = ((arm[j] - at_entry[j]) / TAU).round() * TAU;
            }
            motion.gap[j] = arm[j] - (at_entry[j] + motion.turns[j]);
        }
        motion
    }

    /// A straight line from `from` to `to` at `speed` rad/s on the joint that moves most (at
    /// least one control period long), for reaching a plan's start.
    pub fn line(from: &[f64], to: &[f64], speed: f64, now: f64, continuous: &[bool]) -> Self {
        let turns: Vec<f64> = (0..from.len())
            .map(|j| {
                if continuous[j] {
                    ((from[j] - to[j]) / TAU).round() * TAU
                } else {
                    0.0
                }
            })
            .collect();
        let target: Vec<f64> = to.iter().zip(&turns).map(|(t, k)| t + k).collect();
        let distance = from
            .iter()
            .zip(&target)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let duration = (distance / speed).max(1e-3);
        let middle: Vec<f64> = from
            .iter()
            .zip(&target)
            .map(|(a, b)| 0.5 * (a + b))
            .collect();
        Self {
            waypoints: vec![from.to_vec(), middle, target],
            duration,
            entered_at: now,
            entry: 0.0,
            gap: vec![0.0; from.len()],
            blend: 1.0,
            turns: vec![0.0; from.len()],
        }
    }

    /// The plan's configuration and velocity at plan time `s` (in the planner's branch).
    fn plan_at(&self, s: f64) -> (Vec<f64>, Vec<f64>) {
        let segments = self.waypoints.len() - 1;
        let dt = self.duration / segments as f64;
        let s = s.clamp(0.0, self.duration);
        let k = ((s / dt).floor() as usize).min(segments - 1);
        let u = (s - k as f64 * dt) / dt;
        let (a, b) = (&self.waypoints[k], &self.waypoints[k + 1]);
        let q = a.iter().zip(b).map(|(x, y)| x + u * (y - x)).collect();
        let qdot = if s >= self.duration {
            vec![0.0; a.len()]
        } else {
            a.iter().zip(b).map(|(x, y)| (y - x) / dt).collect()
        };
        (q, qdot)
    }

    /// Slows the closing of the gap so that it alone takes at most `share` of each joint's
    /// `speeds` (the plan's own motion needs the rest).
    pub fn pace_gap(&mut self, speeds: &[f64], share: f64) {
        let needed = self
            .gap
            .iter()
            .zip(speeds)
            .map(|(g, s)| g.abs() / (s * share))
            .fold(0.0, f64::max);
        self.blend = self.blend.max(needed);
    }

    /// How long the gap to the plan takes to close, seconds.
    pub fn blend(&self) -> f64 {
        self.blend
    }

    /// The plan's configuration at plan time `s`, in the arm's branch (no gap).
    pub fn at_plan_time(&self, s: f64) -> Vec<f64> {
        let (q, _) = self.plan_at(s);
        q.iter().zip(&self.turns).map(|(x, k)| x + k).collect()
    }

    /// The plan time at wall time `now`.
    pub fn plan_time(&self, now: f64) -> f64 {
        (self.entry + (now - self.entered_at).max(0.0)).min(self.duration)
    }

    /// The commanded state at wall time `now`, in the arm's branch.
    pub fn reference(&self, now: f64) -> Reference {
        let s = self.plan_time(now);
        let (mut q, mut qdot) = self.plan_at(s);
        let elapsed = (now - self.entered_at).max(0.0);
        let closing = elapsed < self.blend;
        let left = (1.0 - elapsed / self.blend).max(0.0);
        for j in 0..q.len() {
            q[j] += self.turns[j] + self.gap[j] * left;
            if closing {
                qdot[j] -= self.gap[j] / self.blend;
            }
        }
        Reference {
            plan_time: s,
            q,
            qdot,
            finished: s >= self.duration && !closing,
        }
    }

    /// The waypoint nearest plan time `s`, kept off the fixed start and goal.
    pub fn waypoint_at(&self, s: f64) -> usize {
        let segments = self.waypoints.len() - 1;
        let k = (s / self.duration * segments as f64).round() as usize;
        k.clamp(1, segments - 1)
    }

    /// `q`, read from the arm, in the planner's branch.
    pub fn to_plan_branch(&self, q: &[f64]) -> Vec<f64> {
        q.iter().zip(&self.turns).map(|(x, k)| x - k).collect()
    }

    /// The plan time of waypoint `k`.
    pub fn time_of(&self, k: usize) -> f64 {
        self.duration * k as f64 / (self.waypoints.len() - 1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> Vec<Vec<f64>> {
        vec![vec![0.0, 1.0], vec![1.0, 1.0], vec![1.0, 3.0]]
    }

    #[test]
    fn a_plan_plays_linearly_between_waypoints() {
        let m = Motion::enter(plan(), 2.0, (10.0, 0.0), &[0.0, 1.0], &[false, false], 0.5);
        let r = m.reference(10.5);
        assert_eq!(r.plan_time, 0.5);
        assert_eq!(r.q, vec![0.5, 1.0]);
        assert_eq!(r.qdot, vec![1.0, 0.0]);
        let r = m.reference(11.5);
        assert_eq!(r.q, vec![1.0, 2.0]);
        assert_eq!(r.qdot, vec![0.0, 2.0]);
        assert!(!r.finished);
        let end = m.reference(13.0);
        assert!(end.finished);
        assert_eq!(end.q, vec![1.0, 3.0]);
        assert_eq!(end.qdot, vec![0.0, 0.0]);
    }

    #[test]
    fn entering_from_off_the_plan_closes_the_gap_over_the_blend() {
        // Enter at plan time 1.0 (waypoint 1, [1, 1]) with the arm at [1.2, 0.9].
        let m = Motion::enter(plan(), 2.0, (0.0, 1.0), &[1.2, 0.9], &[false, false], 0.5);
        let r0 = m.reference(0.0);
        assert!((r0.q[0] - 1.2).abs() < 1e-12 && (r0.q[1] - 0.9).abs() < 1e-12);
        // The velocity carries the gap's closing: -0.2 / 0.5 and 0.1 / 0.5 + the plan's 2.
        assert!((r0.qdot[0] + 0.4).abs() < 1e-12 && (r0.qdot[1] - 2.2).abs() < 1e-12);
        let r = m.reference(0.5);
        assert!((r.q[0] - 1.0).abs() < 1e-12 && (r.q[1] - 2.0).abs() < 1e-12);
        assert_eq!(r.qdot, vec![0.0, 2.0]);
    }

    #[test]
    fn continuous_joints_follow_the_arm_s_turn() {
        let turn = std::f64::consts::TAU;
        let m = Motion::enter(
            plan(),
            2.0,
            (0.0, 0.0),
            &[turn, 1.0 + turn],
            &[true, false],
            0.5,
        );
        // Joint 0 is continuous: the plan is shifted a whole turn; joint 1 is not: the gap is
        // closed over the blend.
        let r = m.reference(0.0);
        assert!((r.q[0] - turn).abs() < 1e-12 && (r.q[1] - (1.0 + turn)).abs() < 1e-12);
        let later = m.reference(0.5);
        assert!((later.q[0] - (0.5 + turn)).abs() < 1e-12);
        assert!((later.q[1] - 1.0).abs() < 1e-12);
        let back = m.to_plan_branch(&[turn + 0.3, 2.0]);
        assert!((back[0] - 0.3).abs() < 1e-12 && back[1] == 2.0);
    }

    #[test]
    fn waypoints_by_time_stay_off_start_and_goal() {
        let m = Motion::enter(vec![vec![0.0]; 5], 4.0, (0.0, 0.0), &[0.0], &[false], 1.0);
        assert_eq!(m.waypoint_at(0.0), 1);
        assert_eq!(m.waypoint_at(1.4), 1);
        assert_eq!(m.waypoint_at(1.6), 2);
        assert_eq!(m.waypoint_at(4.0), 3);
        assert_eq!(m.time_of(2), 2.0);
    }

    #[test]
    fn a_line_moves_at_its_speed() {
        let m = Motion::line(&[0.0, 0.0], &[1.0, -0.5], 0.5, 0.0, &[false, false]);
        let r = m.reference(1.0);
        assert!((r.q[0] - 0.5).abs() < 1e-12 && (r.q[1] + 0.25).abs() < 1e-12);
        assert!((r.qdot[0] - 0.5).abs() < 1e-12);
        assert!(m.reference(2.0).finished);
    }
}
