"""amend: a robot learns a cost w . phi(xi) from a person's corrections to its motion.

Zhang and Dragan, "Learning from Extrapolated Corrections" (ICRA 2019), from Python with
NumPy arrays in and out. Every name is documented in the stubs (``__init__.pyi``); the
computation is the Rust workspace's (crates/amend-core, -robot, -plan, -learn, -sim).
"""

from amend._amend import (
    DEFAULT_RESTARTS,
    AmendError,
    Interpreter,
    Learner,
    Norm,
    Plan,
    Robot,
    Scene,
    Step,
    Task,
    __version__,
    extrapolate,
    extrapolate_many,
    plan,
    propagation,
    run_experiment,
    step,
)
from amend import learners

__all__ = [
    "DEFAULT_RESTARTS",
    "AmendError",
    "Interpreter",
    "Learner",
    "Norm",
    "Plan",
    "Robot",
    "Scene",
    "Step",
    "Task",
    "__version__",
    "extrapolate",
    "extrapolate_many",
    "learners",
    "plan",
    "propagation",
    "run_experiment",
    "step",
]
