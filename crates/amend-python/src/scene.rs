//! `amend.Scene`: a table, objects, a start and a goal, and the features of trajectories there.

use std::sync::{Arc, Mutex};

use amend_plan::{RobotTask, TaskSettings};
use amend_robot::{BUILTIN_SCENES, FeatureSet, Robot, Scene, builtin_scene};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{AmendError, amend_err, flat_array, guarded, trajectory, vector_array};
use crate::robot::PyRobot;

/// Planning tasks a scene keeps built, one per task settings, the most recent last.
const CACHED_TASKS: usize = 8;

/// A scene for a robot, with its features.
#[pyclass(module = "amend._amend", name = "Scene", frozen)]
pub struct PyScene {
    pub(crate) robot: Arc<Robot>,
    pub(crate) scene: Scene,
    pub(crate) features: FeatureSet,
    /// The planning tasks of recent `amend.plan` calls (building one, the collision model and
    /// the features, costs more than half a plan of the study task), by their settings.
    tasks: Mutex<Vec<(TaskSettings, Arc<RobotTask>)>>,
}

impl PyScene {
    fn new(robot: Arc<Robot>, scene: Scene) -> Self {
        let features = FeatureSet::from_scene(Arc::clone(&robot), &scene);
        Self {
            robot,
            scene,
            features,
            tasks: Mutex::new(Vec::new()),
        }
    }

    /// The planning task of this scene under `settings`, built once and kept (the last
    /// `CACHED_TASKS` settings); refused settings are an error naming the bad value. Needs no
    /// GIL; threads share the built tasks.
    pub(crate) fn robot_task(&self, settings: TaskSettings) -> Result<Arc<RobotTask>, String> {
        {
            let mut tasks = self.tasks.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(k) = tasks.iter().position(|(s, _)| *s == settings) {
                let hit = tasks.remove(k);
                let task = Arc::clone(&hit.1);
                tasks.push(hit);
                return Ok(task);
            }
        }
        // Built outside the lock: other threads plan meanwhile (two may build the same task
        // once; either copy is the same task).
        let task = Arc::new(
            RobotTask::new(
                Arc::clone(&self.robot),
                self.scene.clone(),
                settings.clone(),
            )
            .map_err(|e| e.to_string())?,
        );
        let mut tasks = self.tasks.lock().unwrap_or_else(|e| e.into_inner());
        if !tasks.iter().any(|(s, _)| *s == settings) {
            if tasks.len() == CACHED_TASKS {
                tasks.remove(0);
            }
            tasks.push((settings, Arc::clone(&task)));
        }
        Ok(task)
    }

    /// A trajectory of this scene's robot: (n, D) with every waypoint within the limits.
    pub(crate) fn check_trajectory(
        &self,
        obj: &Bound<'_, PyAny>,
        what: &str,
    ) -> PyResult<amend_core::Trajectory> {
        let xi = trajectory(obj, what)?;
        for (t, q) in xi.waypoints().enumerate() {
            self.robot
                .check_configuration(q)
                .map_err(|e| amend_err(format!("waypoint {t} of {what}: {e}")))?;
        }
        Ok(xi)
    }
}

fn robot_of(robot: Option<&PyRobot>) -> Arc<Robot> {
    robot.map_or_else(|| Arc::new(Robot::jaco2()), |r| Arc::clone(&r.inner))
}

#[pymethods]
impl PyScene {
    /// A built-in scene: study-wide, study-conflict, prior-art, practice, study-wide-taught,
    /// study-conflict-taught.
    #[staticmethod]
    #[pyo3(signature = (name, robot = None))]
    fn builtin(name: &str, robot: Option<&PyRobot>) -> PyResult<Self> {
        let robot = robot_of(robot);
        if builtin_scene(name).is_none() {
            let names: Vec<&str> = BUILTIN_SCENES.iter().map(|(n, _)| *n).collect();
            let hint = amend_core::closest(&name.to_ascii_lowercase().replace('_', "-"), &names)
                .map(|n| format!(" (did you mean '{n}'?)"))
                .unwrap_or_default();
            return Err(AmendError::new_err(format!(
                "'{name}' is not a built-in scene ({}){hint}",
                names.join(", ")
            )));
        }
        let scene = Scene::builtin(name, &robot).map_err(amend_err)?;
        Ok(Self::new(robot, scene))
    }

    /// A scene TOML file (the format of the repository's scenes/).
    #[staticmethod]
    #[pyo3(signature = (path, robot = None))]
    fn load(path: std::path::PathBuf, robot: Option<&PyRobot>) -> PyResult<Self> {
        let robot = robot_of(robot);
        let scene = Scene::from_file(&path, &robot).map_err(amend_err)?;
        Ok(Self::new(robot, scene))
    }

    /// The built-in scenes' names.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        BUILTIN_SCENES.iter().map(|(n, _)| *n).collect()
    }

    /// The scene's name.
    #[getter]
    fn name(&self) -> String {
        self.scene.name().to_string()
    }

    /// The robot the scene is posed for.
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot {
            inner: Arc::clone(&self.robot),
        }
    }

    /// The start configuration.
    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vector_array(py, self.scene.start().to_vec())
    }

    /// The goal configuration.
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vector_array(py, self.scene.goal().to_vec())
    }

    /// The feature names, in order: efficiency, table, over_table, laptop, ...
    #[getter]
    fn feature_names(&self) -> Vec<String> {
        self.features
            .names()
            .into_iter()
            .map(String::from)
            .collect()
    }

    /// The scene's [preferences]: the weights a person teaches, name -> weight.
    #[getter]
    fn preferences<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for (name, w) in self.scene.preferences() {
            out.set_item(name, w)?;
        }
        Ok(out)
    }

    /// Every feature of trajectory xi (n x D): a dict name -> phi_k(xi); with
    /// `gradients=True`, the pair (values, name -> (n, D) gradient).
    #[pyo3(signature = (xi, gradients = false))]
    fn features<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        gradients: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let xi = self.check_trajectory(xi, "xi")?;
        let set = &self.features;
        let names = set.names();
        let values = PyDict::new(py);
        if !gradients {
            let phi = guarded(|| set.evaluate(&xi))?;
            for (name, v) in names.iter().zip(phi) {
                values.set_item(*name, v)?;
            }
            return Ok(values.into_any());
        }
        let flat = xi.as_flat().len();
        let (phi, grad) = guarded(|| {
            let mut phi = vec![0.0; set.len()];
            let mut grad = vec![0.0; set.len() * flat];
            set.values_and_gradients(xi.as_flat(), &mut set.workspace(), &mut phi, &mut grad)
                .map(|()| (phi, grad))
        })?;
        let grads = PyDict::new(py);
        for (k, name) in names.iter().enumerate() {
            values.set_item(*name, phi[k])?;
            let block = grad[k * flat..(k + 1) * flat].to_vec();
            grads.set_item(*name, flat_array(py, xi.len(), xi.dof(), block))?;
        }
        Ok((values, grads).into_pyobject(py)?.into_any())
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene('{}', robot='{}', features={:?})",
            self.scene.name(),
            self.robot.name(),
            self.features.names()
        )
    }
}
