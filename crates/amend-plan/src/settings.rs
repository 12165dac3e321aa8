//! Planner settings, every field documented with its default and its range.

use serde::{Deserialize, Serialize};

use crate::error::TaskError;

/// Which algorithm solves the problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Levenberg-Marquardt on the efficiency term plus a quadratic penalty for the constraints,
    /// with the exact efficiency curvature and Gauss-Newton curvature of the penalty, solved as
    /// a block-tridiagonal band system; joint limits by projection. The default: see
    /// docs/PLANNER.md for the comparison.
    #[default]
    PenaltyGaussNewton,
    /// TrajOpt's sequential convex optimisation: linearised costs, the efficiency term exact,
    /// l1 penalties on linearised constraints, a trust box, each subproblem a QP solved by
    /// Clarabel.
    TrustRegionQp,
}

/// How the planner runs. `Settings::default()` is what `amend plan` uses.
///
/// The fields are public; [`Settings::validate`] checks their ranges, and [`crate::plan`],
/// [`crate::plan_multistart`] and [`crate::RobotTask::new`] refuse settings it rejects
/// before any solving.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// The algorithm. Default: [`Method::PenaltyGaussNewton`].
    pub method: Method,
    /// Iterations allowed in all (each solves one linear system or QP), at least 1.
    /// Default 300.
    pub max_iterations: usize,
    /// Stop when a step improves the objective by less than this fraction of it (plus this
    /// much in absolute terms); finite, >= 0. Default 1e-4, TrajOpt's.
    pub tolerance: f64,
    /// First penalty coefficient on constraint violations; finite, > 0. Default: 1e4 for the
    /// quadratic penalty, 10 (TrajOpt's) for the l1 penalty of the QP method.
    pub penalty: Option<f64>,
    /// Factor by which the penalty grows while constraints stay violated; finite, > 1.
    /// Default 10.
    pub penalty_growth: f64,
    /// How many times the penalty may grow. Default 5.
    pub max_penalty_increases: usize,
    /// The quadratic penalty acts on g < buffer rather than g < 0, so that its small residual
    /// violation still leaves g >= 0 (constraint units, metres for collisions); finite, >= 0.
    /// Default 0.005.
    pub buffer: f64,
    /// A constraint counts as satisfied when g >= -feasibility_tolerance; finite, >= 0.
    /// Default 1e-4.
    pub feasibility_tolerance: f64,
    /// Penalty method: polish a converged plan that the buffer held off an obstacle with the
    /// trust-region QP method (exact on the constraints), which brings it to the margin itself:
    /// a plan up to `buffer` closer to the obstacle and cheaper by what the buffer cost.
    /// Default false (docs/PLANNER.md, "Precision").
    pub polish: bool,
    /// QP method: initial half-width of the trust box (radians); finite, > 0. Default 0.1,
    /// TrajOpt's.
    pub trust_box: f64,
    /// QP method: factor applied to the trust box after a rejected step, in (0, 1).
    /// Default 0.1.
    pub trust_shrink: f64,
    /// QP method: factor applied to the trust box after an accepted step; finite, >= 1.
    /// Default 1.5.
    pub trust_expand: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            method: Method::default(),
            max_iterations: 300,
            tolerance: 1e-4,
            penalty: None,
            penalty_growth: 10.0,
            max_penalty_increases: 5,
            buffer: 0.005,
            feasibility_tolerance: 1e-4,
            polish: false,
            trust_box: 0.1,
            trust_shrink: 0.1,
            trust_expand: 1.5,
        }
    }
}

impl Settings {
    /// The precise planner: the default's method, to a tolerance of 1e-6 and polished
    /// ([`Settings::polish`]). On the benchmark set it ends within 1e-5 relative of a
    /// converged reference on every problem, where the default ends within 1e-4 on most and
    /// up to 5e-2 off on one (docs/PLANNER.md, "Precision"; tested).
    pub fn precise() -> Self {
        Self {
            tolerance: 1e-6,
            polish: true,
            ..Self::default()
        }
    }

    /// Checks every field against its range (Clarabel's `settings.validate()`): the first
    /// field out of range is an error naming it, its value and what was expected. The fields
    /// of the QP method are checked whichever method is chosen.
    ///
    /// # Examples
    ///
    /// ```
    /// use amend_plan::Settings;
    ///
    /// assert!(Settings::default().validate().is_ok());
    /// let bad = Settings { trust_shrink: 2.0, ..Settings::default() };
    /// let message = bad.validate().unwrap_err().to_string();
    /// assert_eq!(message, "the planner setting trust_shrink is 2, expected a factor in (0, 1)");
    /// ```
    pub fn validate(&self) -> Result<(), TaskError> {
        let check = |field: &'static str, value: f64, ok: bool, expected: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(TaskError::PlannerSetting {
                    field,
                    value,
                    expected,
                })
            }
        };
        // Comparisons with NaN are false, so NaN fails every check.
        let finite_at_least = |v: f64, low: f64| v.is_finite() && v >= low;
        let finite_above = |v: f64, low: f64| v.is_finite() && v > low;
        check(
            "max_iterations",
            self.max_iterations as f64,
            self.max_iterations >= 1,
            "an integer >= 1",
        )?;
        check(
            "tolerance",
            self.tolerance,
            finite_at_least(self.tolerance, 0.0),
            "a finite number >= 0",
        )?;
        if let Some(penalty) = self.penalty {
            check(
                "penalty",
                penalty,
                finite_above(penalty, 0.0),
                "a finite number > 0",
            )?;
        }
        check(
            "penalty_growth",
            self.penalty_growth,
            finite_above(self.penalty_growth, 1.0),
            "a finite factor > 1",
        )?;
        check(
            "buffer",
            self.buffer,
            finite_at_least(self.buffer, 0.0),
            "a finite number >= 0 (constraint units)",
        )?;
        check(
            "feasibility_tolerance",
            self.feasibility_tolerance,
            finite_at_least(self.feasibility_tolerance, 0.0),
            "a finite number >= 0 (constraint units)",
        )?;
        check(
            "trust_box",
            self.trust_box,
            finite_above(self.trust_box, 0.0),
            "a finite number of radians > 0",
        )?;
        check(
            "trust_shrink",
            self.trust_shrink,
            self.trust_shrink > 0.0 && self.trust_shrink < 1.0,
            "a factor in (0, 1)",
        )?;
        check(
            "trust_expand",
            self.trust_expand,
            finite_at_least(self.trust_expand, 1.0),
            "a finite factor >= 1",
        )
    }

    /// The first penalty coefficient for the chosen method.
    pub fn initial_penalty(&self) -> f64 {
        self.penalty.unwrap_or(match self.method {
            Method::PenaltyGaussNewton => 1e4,
            Method::TrustRegionQp => 10.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use amend_robot::{Robot, Scene};

    use super::*;
    use crate::{RobotTask, Status, TaskSettings, plan, plan_multistart, straight_line};

    /// Asserts that `settings` is refused for `field` at `value` (as printed), with the message
    /// naming both.
    fn refused(settings: Settings, field: &str, value: &str) {
        let error = settings.validate().unwrap_err();
        assert!(
            matches!(&error, TaskError::PlannerSetting { field: f, .. } if *f == field),
            "{field} = {value}: {error:?}"
        );
        let message = error.to_string();
        assert!(
            message.contains(&format!("setting {field} is {value}, expected ")),
            "{field} = {value}: {message}"
        );
    }

    fn accepted(settings: Settings) {
        if let Err(e) = settings.validate() {
            panic!("{settings:?}: {e}");
        }
    }

    fn with(change: impl FnOnce(&mut Settings)) -> Settings {
        let mut settings = Settings::default();
        change(&mut settings);
        settings
    }

    #[test]
    fn the_defaults_are_valid_for_both_methods() {
        accepted(Settings::default());
        accepted(with(|s| s.method = Method::TrustRegionQp));
    }

    #[test]
    fn max_iterations_must_be_at_least_one() {
        refused(with(|s| s.max_iterations = 0), "max_iterations", "0");
        accepted(with(|s| s.max_iterations = 1));
    }

    #[test]
    fn tolerance_must_be_finite_and_not_negative() {
        refused(with(|s| s.tolerance = -1e-4), "tolerance", "-0.0001");
        refused(with(|s| s.tolerance = f64::NAN), "tolerance", "NaN");
        refused(with(|s| s.tolerance = f64::INFINITY), "tolerance", "inf");
        accepted(with(|s| s.tolerance = 0.0));
    }

    #[test]
    fn penalty_must_be_finite_and_positive() {
        refused(with(|s| s.penalty = Some(0.0)), "penalty", "0");
        refused(with(|s| s.penalty = Some(-10.0)), "penalty", "-10");
        refused(with(|s| s.penalty = Some(f64::NAN)), "penalty", "NaN");
        accepted(with(|s| s.penalty = Some(1e-3)));
        accepted(with(|s| s.penalty = None));
    }

    #[test]
    fn penalty_growth_must_exceed_one() {
        refused(with(|s| s.penalty_growth = 1.0), "penalty_growth", "1");
        refused(with(|s| s.penalty_growth = 0.5), "penalty_growth", "0.5");
        refused(
            with(|s| s.penalty_growth = f64::NAN),
            "penalty_growth",
            "NaN",
        );
        accepted(with(|s| s.penalty_growth = 1.01));
    }

    #[test]
    fn buffer_must_be_finite_and_not_negative() {
        refused(with(|s| s.buffer = -0.005), "buffer", "-0.005");
        refused(with(|s| s.buffer = f64::NAN), "buffer", "NaN");
        accepted(with(|s| s.buffer = 0.0));
    }

    #[test]
    fn feasibility_tolerance_must_be_finite_and_not_negative() {
        refused(
            with(|s| s.feasibility_tolerance = -1e-4),
            "feasibility_tolerance",
            "-0.0001",
        );
        refused(
            with(|s| s.feasibility_tolerance = f64::NAN),
            "feasibility_tolerance",
            "NaN",
        );
        accepted(with(|s| s.feasibility_tolerance = 0.0));
    }

    #[test]
    fn trust_box_must_be_finite_and_positive() {
        refused(with(|s| s.trust_box = 0.0), "trust_box", "0");
        refused(with(|s| s.trust_box = -0.1), "trust_box", "-0.1");
        refused(with(|s| s.trust_box = f64::NAN), "trust_box", "NaN");
        accepted(with(|s| s.trust_box = 1e-3));
    }

    #[test]
    fn trust_shrink_must_be_in_the_open_unit_interval() {
        refused(with(|s| s.trust_shrink = 2.0), "trust_shrink", "2");
        refused(with(|s| s.trust_shrink = 1.0), "trust_shrink", "1");
        refused(with(|s| s.trust_shrink = 0.0), "trust_shrink", "0");
        refused(with(|s| s.trust_shrink = f64::NAN), "trust_shrink", "NaN");
        accepted(with(|s| s.trust_shrink = 0.5));
    }

    #[test]
    fn trust_expand_must_be_at_least_one() {
        refused(with(|s| s.trust_expand = 0.9), "trust_expand", "0.9");
        refused(with(|s| s.trust_expand = f64::NAN), "trust_expand", "NaN");
        refused(
            with(|s| s.trust_expand = f64::INFINITY),
            "trust_expand",
            "inf",
        );
        accepted(with(|s| s.trust_expand = 1.0));
    }

    /// Bad settings are refused where they enter: at `RobotTask::new`, and by `plan` and
    /// `plan_multistart` before any iteration.
    #[test]
    fn bad_settings_are_refused_before_any_solving() {
        let robot = Arc::new(Robot::jaco2());
        let scene = Scene::builtin("study-wide", &robot).unwrap();
        let bad = with(|s| s.trust_shrink = 2.0);
        let task = TaskSettings {
            planner: bad.clone(),
            ..TaskSettings::default()
        };
        let error = RobotTask::new(Arc::clone(&robot), scene.clone(), task).unwrap_err();
        assert!(
            matches!(error, TaskError::PlannerSetting { field: "trust_shrink", value, .. } if value == 2.0),
            "{error:?}"
        );

        let task = RobotTask::new(robot, scene, TaskSettings::default()).unwrap();
        let weights = vec![0.0; task.features().len()];
        let problem = task.problem(&weights).unwrap();
        let init = straight_line(&problem, 11).unwrap();
        let expected = Status::NumericalFailure(bad.validate().unwrap_err().to_string());
        let solution = plan(&problem, &init, &bad);
        assert_eq!(solution.status, expected);
        assert_eq!(solution.iterations, 0);
        assert_eq!(solution.trajectory, init);
        let seeds = vec![init.clone(), init.clone()];
        let best = plan_multistart(&problem, &seeds, &bad).unwrap();
        assert_eq!(best.status, expected);
        assert_eq!(best.iterations, 0);
    }
}
