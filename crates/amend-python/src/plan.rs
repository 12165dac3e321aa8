//! `amend.plan`, its result `amend.Plan`, and `amend.Task` (a scene learning some features).

use std::sync::{Arc, Mutex};

use amend_core::Trajectory;
use amend_learn::{SceneTask, Task};
use amend_plan::{Method, Solution, TaskSettings, plan_multistart, via_point_seeds};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::convert::{AmendError, amend_err, guarded, trajectory_array, vector, vector_array};
use crate::scene::PyScene;

/// How far the via-point seeds reach, radians per joint (as `amend plan`).
const SEED_AMPLITUDE: f64 = 0.6;

/// Every planner method, by the name `amend plan --method` takes.
const METHODS: [(Method, &str); 2] = [
    (Method::PenaltyGaussNewton, "penalty-gauss-newton"),
    (Method::TrustRegionQp, "trust-region-qp"),
];

/// The name of `method` (an exhaustive match: a new method fails to compile until named).
fn method_name(method: Method) -> &'static str {
    match method {
        Method::PenaltyGaussNewton => METHODS[0].1,
        Method::TrustRegionQp => METHODS[1].1,
    }
}

/// A planner method by name, as `amend plan --method` parses it.
pub(crate) fn method_arg(name: &str) -> PyResult<Method> {
    if let Some((m, _)) = METHODS.iter().find(|(_, n)| *n == name) {
        return Ok(*m);
    }
    let names: Vec<&str> = METHODS.iter().map(|(_, n)| *n).collect();
    let hint = amend_core::closest(&name.trim().to_ascii_lowercase().replace('_', "-"), &names)
        .map(|n| format!(" (did you mean '{n}'?)"))
        .unwrap_or_default();
    Err(AmendError::new_err(format!(
        "method '{name}' is not a planner method, expected one of: {}{hint}",
        names.join(", ")
    )))
}

/// A plan: the trajectory and how the solve ended.
#[pyclass(module = "amend._amend", name = "Plan", frozen)]
pub struct PyPlan {
    /// The planned trajectory, (n, D).
    #[pyo3(get)]
    pub(crate) trajectory: Py<PyArray2<f64>>,
    /// lambda * efficiency + w . phi at the trajectory.
    #[pyo3(get)]
    pub(crate) cost: f64,
    /// lambda * efficiency alone.
    #[pyo3(get)]
    smoothness: f64,
    /// The named parts of the cost, name -> w_k phi_k.
    #[pyo3(get)]
    terms: Py<PyDict>,
    /// The status's stable name: converged, iteration-limit, infeasible, ...
    #[pyo3(get)]
    pub(crate) status: &'static str,
    /// Why, for the statuses that carry a reason.
    #[pyo3(get)]
    reason: Option<String>,
    /// Wall-clock time of the solve, seconds.
    #[pyo3(get)]
    time: f64,
    /// Solver iterations, over every seed.
    #[pyo3(get)]
    iterations: usize,
    /// The smallest constraint value near activity (>= 0: satisfied), None if none is near.
    #[pyo3(get)]
    min_constraint: Option<f64>,
    pub(crate) solution: Solution,
}

impl PyPlan {
    pub(crate) fn new(py: Python<'_>, solution: Solution) -> PyResult<Self> {
        let terms = PyDict::new(py);
        for (name, value) in &solution.cost.terms {
            terms.set_item(name, value)?;
        }
        Ok(Self {
            trajectory: trajectory_array(py, &solution.trajectory).unbind(),
            cost: solution.cost.total,
            smoothness: solution.cost.smoothness,
            terms: terms.unbind(),
            status: solution.status.name(),
            reason: solution.status.reason().map(String::from),
            time: solution.time.as_secs_f64(),
            iterations: solution.iterations,
            min_constraint: solution.min_constraint,
            solution,
        })
    }
}

#[pymethods]
impl PyPlan {
    /// Whether the planner converged to an admissible plan.
    #[getter]
    fn converged(&self) -> bool {
        self.solution.status.is_success()
    }

    fn __repr__(&self) -> String {
        format!(
            "Plan(status='{}', cost={:.6}, n={}, time={:.4} s)",
            self.status,
            self.cost,
            self.solution.trajectory.len(),
            self.time
        )
    }
}

/// Feature weights as a dict name -> w (unnamed features get 0) or one number per feature.
fn weights(features: &amend_robot::FeatureSet, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(dict) = obj.cast::<PyDict>() {
        let mut pairs = Vec::new();
        for (k, v) in dict.iter() {
            let name: String = k
                .cast::<PyString>()
                .map_err(|_| AmendError::new_err("weights: the keys must be feature names"))?
                .to_cow()?
                .into_owned();
            let w: f64 = v.extract().map_err(|_| {
                AmendError::new_err(format!("the weight of {name} must be a number"))
            })?;
            pairs.push((name, w));
        }
        return features.weights(&pairs).map_err(amend_err);
    }
    let w = vector(obj, "weights")?;
    if w.len() != features.len() {
        return Err(AmendError::new_err(format!(
            "{} weights given, expected {} (one per feature: {})",
            w.len(),
            features.len(),
            features.names().join(", ")
        )));
    }
    Ok(w)
}

/// A plan for `weights` in `scene` (start and goal from the scene), as `amend plan` makes it.
#[pyfunction]
#[pyo3(signature = (scene, weights, waypoints = 21, init = None, restarts = amend_plan::DEFAULT_RESTARTS, duration = None, smoothness = 1.0, margin = 0.02, method = "penalty-gauss-newton"))]
#[allow(clippy::too_many_arguments)]
pub fn plan(
    py: Python<'_>,
    scene: &PyScene,
    weights: &Bound<'_, PyAny>,
    waypoints: usize,
    init: Option<&Bound<'_, PyAny>>,
    restarts: usize,
    duration: Option<f64>,
    smoothness: f64,
    margin: f64,
    method: &str,
) -> PyResult<PyPlan> {
    let method = method_arg(method)?;
    let w = self::weights(&scene.features, weights)?;
    let init = init
        .map(|xi| scene.check_trajectory(xi, "init"))
        .transpose()?;
    if init.is_none() && waypoints < 3 {
        return Err(AmendError::new_err(format!(
            "waypoints is {waypoints}, expected at least 3"
        )));
    }
    let mut settings = TaskSettings {
        smoothness,
        margin,
        duration,
        ..TaskSettings::default()
    };
    settings.planner.method = method;
    let solution = py.detach(|| {
        guarded(|| -> Result<Solution, String> {
            let task = scene.robot_task(settings)?;
            let problem = task.problem(&w).map_err(|e| e.to_string())?;
            let first = match init {
                Some(xi) => xi,
                None => {
                    amend_plan::straight_line(&problem, waypoints).map_err(|e| e.to_string())?
                }
            };
            let n = first.len();
            let mut seeds = vec![first];
            seeds.extend(
                via_point_seeds(&problem, n, restarts, SEED_AMPLITUDE)
                    .map_err(|e| e.to_string())?,
            );
            plan_multistart(&problem, &seeds, &task.settings().planner)
                .ok_or_else(|| "no seed to plan from".to_string())
        })
    })?;
    PyPlan::new(py, solution)
}

/// A learning task: a robot in a scene learning some of its features.
#[pyclass(module = "amend._amend", name = "Task", frozen)]
pub struct PyTask {
    pub(crate) task: Arc<SceneTask>,
    pub(crate) truth: Option<Vec<f64>>,
    pub(crate) robot: Arc<amend_robot::Robot>,
    restarts: usize,
    /// The same task under the other planner methods, built on first use by `plan(method=)`.
    variants: Mutex<Vec<(Method, Arc<SceneTask>)>>,
}

impl PyTask {
    /// The task of `scene` as `amend step` poses it, planned by `method`.
    pub(crate) fn build(
        scene: &PyScene,
        features: Option<Vec<String>>,
        waypoints: usize,
        restarts: usize,
        method: Method,
    ) -> PyResult<Self> {
        if waypoints < 3 {
            return Err(AmendError::new_err(format!(
                "waypoints is {waypoints}, expected at least 3"
            )));
        }
        let robot = Arc::clone(&scene.robot);
        let mut settings = TaskSettings::default();
        settings.planner.method = method;
        let (task, truth) = match features {
            Some(names) => {
                let names: Vec<&str> = names.iter().map(String::as_str).collect();
                let task = SceneTask::new(
                    Arc::clone(&robot),
                    scene.scene.clone(),
                    &names,
                    settings,
                    waypoints,
                    restarts,
                )
                .map_err(amend_err)?;
                (task, None)
            }
            None => {
                let p = SceneTask::from_preferences(
                    Arc::clone(&robot),
                    scene.scene.clone(),
                    settings,
                    waypoints,
                    restarts,
                )
                .map_err(amend_err)?;
                (p.task, p.truth)
            }
        };
        Ok(Self {
            task: Arc::new(task),
            truth,
            robot,
            restarts,
            variants: Mutex::new(Vec::new()),
        })
    }

    /// This task planned by `method`: itself, or the same task built with that method.
    fn with_method(&self, method: Method) -> PyResult<Arc<SceneTask>> {
        let own = self.task.robot_task().settings();
        if own.planner.method == method {
            return Ok(Arc::clone(&self.task));
        }
        let mut variants = self.variants.lock().expect("not poisoned");
        if let Some((_, t)) = variants.iter().find(|(m, _)| *m == method) {
            return Ok(Arc::clone(t));
        }
        let mut settings = own.clone();
        settings.planner.method = method;
        let names: Vec<&str> = self
            .task
            .feature_names()
            .iter()
            .map(String::as_str)
            .collect();
        let task = SceneTask::new(
            Arc::clone(&self.robot),
            self.task.robot_task().scene().clone(),
            &names,
            settings,
            self.task.waypoints(),
            self.restarts,
        )
        .map_err(amend_err)?;
        let task = Arc::new(task);
        variants.push((method, Arc::clone(&task)));
        Ok(task)
    }

    /// A trajectory of this task's robot.
    pub(crate) fn check_trajectory(
        &self,
        obj: &Bound<'_, PyAny>,
        what: &str,
    ) -> PyResult<Trajectory> {
        let xi = crate::convert::trajectory(obj, what)?;
        if xi.dof() != self.robot.dof() {
            return Err(AmendError::new_err(format!(
                "{what} has {} joints per waypoint, the robot {} ({})",
                xi.dof(),
                self.robot.dof(),
                self.robot.joint_names().join(", ")
            )));
        }
        Ok(xi)
    }

    /// Learned weights: one finite number per learned feature.
    pub(crate) fn check_weights(&self, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let w = vector(obj, "weights")?;
        amend_learn::check_weights(self.task.as_ref(), &w).map_err(amend_err)?;
        Ok(w)
    }
}

#[pymethods]
impl PyTask {
    /// The task in `scene` learning `features` (default: the scene's [preferences], or every
    /// feature but efficiency), with plans of `waypoints` waypoints.
    #[new]
    #[pyo3(signature = (scene, features = None, waypoints = 21, restarts = amend_plan::DEFAULT_RESTARTS, method = "penalty-gauss-newton"))]
    fn new(
        scene: &PyScene,
        features: Option<Vec<String>>,
        waypoints: usize,
        restarts: usize,
        method: &str,
    ) -> PyResult<Self> {
        let method = method_arg(method)?;
        Self::build(scene, features, waypoints, restarts, method)
    }

    /// The planner method of `plan` and `amend.step`: penalty-gauss-newton or trust-region-qp.
    #[getter]
    fn method(&self) -> &'static str {
        method_name(self.task.robot_task().settings().planner.method)
    }

    /// The learned features' names, in order.
    #[getter]
    fn feature_names(&self) -> Vec<String> {
        self.task.feature_names().to_vec()
    }

    /// The scene's preference weights over the learned features, if it has preferences.
    #[getter]
    fn truth<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.truth.clone().map(|t| vector_array(py, t))
    }

    /// The number of waypoints of every plan.
    #[getter]
    fn waypoints(&self) -> usize {
        self.task.waypoints()
    }

    /// The learned features phi(xi), in the order of `feature_names`.
    fn features<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let xi = self.check_trajectory(xi, "xi")?;
        let task = &self.task;
        let phi = guarded(|| Ok::<_, String>(task.features(&xi)))?;
        Ok(vector_array(py, phi))
    }

    /// The straight line from start to goal: the paper's initial trajectory.
    fn initial<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        trajectory_array(py, &self.task.initial())
    }

    /// Plans with learned weights (one per learned feature), from the straight line and, if
    /// given, also from `warm`, keeping the better; by `method` if given, else the task's.
    #[pyo3(signature = (weights, warm = None, method = None))]
    fn plan(
        &self,
        py: Python<'_>,
        weights: &Bound<'_, PyAny>,
        warm: Option<&Bound<'_, PyAny>>,
        method: Option<&str>,
    ) -> PyResult<PyPlan> {
        let w = self.check_weights(weights)?;
        let warm = warm
            .map(|xi| self.check_trajectory(xi, "warm"))
            .transpose()?;
        let task = match method {
            Some(name) => self.with_method(method_arg(name)?)?,
            None => Arc::clone(&self.task),
        };
        let solution = py.detach(|| guarded(|| Ok::<_, String>(task.plan(&w, warm.as_ref()))))?;
        PyPlan::new(py, solution)
    }

    fn __repr__(&self) -> String {
        format!(
            "Task(features={:?}, waypoints={}, method='{}')",
            self.task.feature_names(),
            self.task.waypoints(),
            self.method()
        )
    }
}
