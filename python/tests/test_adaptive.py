"""The adaptive interpretation from Python: the same readings, beliefs and steps as the command
line's `amend extrapolate --norm adaptive` and `amend step --norm adaptive`."""

import json

import numpy as np
import pytest

import amend
from amend import learners


def test_interpreter_matches_the_command_line_with_a_history(run_amend):
    xi = np.zeros((21, 1))
    first, second = {13: [0.5]}, {18: [0.8]}
    reader = amend.Interpreter("adaptive")
    assert reader.adaptive and reader.name == "adaptive"
    prior = reader.belief["probabilities"]
    np.testing.assert_allclose(prior, np.full(len(prior), 1.0 / len(prior)), rtol=1e-15)
    reader.interpret(xi, first)
    xibar = reader.interpret(xi, second)
    trajectory = {"waypoints": xi.tolist()}
    cli = run_amend(
        "extrapolate", "--norm", "adaptive",
        stdin=json.dumps({
            "trajectory": trajectory,
            "corrections": [{"index": 18, "q": [0.8]}],
            "history": [{"trajectory": trajectory, "corrections": [{"index": 13, "q": [0.5]}]}],
        }),
    )
    np.testing.assert_array_equal(xibar, np.array(cli["trajectory"]["waypoints"]))
    np.testing.assert_array_equal(reader.belief["probabilities"], cli["belief"]["probabilities"])
    assert reader.belief["candidates"] == cli["belief"]["candidates"]
    assert reader.belief["mode"] == cli["belief"]["mode"] == reader.norm.name
    # One call with "adaptive" reads with a belief from the prior, like a fresh interpreter.
    np.testing.assert_array_equal(
        amend.extrapolate(xi, first, "adaptive"), amend.Interpreter("adaptive").interpret(xi, first)
    )


def test_a_refused_correction_leaves_the_belief():
    reader = amend.Interpreter("adaptive:euclidean,rbf:3")
    reader.interpret(np.zeros((11, 1)), {5: [0.3]})
    before = reader.belief["probabilities"].copy()
    with pytest.raises(amend.AmendError, match="goal is fixed"):
        reader.interpret(np.zeros((11, 1)), {10: [0.3]})
    np.testing.assert_array_equal(reader.belief["probabilities"], before)
    copy = reader.copy()
    copy.interpret(np.zeros((11, 1)), {3: [0.3]})
    np.testing.assert_array_equal(reader.belief["probabilities"], before)


def test_an_adaptive_norm_is_not_a_norm():
    with pytest.raises(amend.AmendError, match=r"amend.Interpreter\('adaptive'\)"):
        amend.Norm("adaptive")
    fixed = amend.Interpreter("velocity")
    assert not fixed.adaptive and fixed.belief is None and fixed.norm == amend.Norm.velocity()


def test_two_adaptive_steps_match_the_command_line(scene, run_amend):
    c1 = [4.3, 2.6, 0.0, 2.0, -1.6, 2.6, 0.0]
    c2 = [4.4, 2.5, 0.0, 1.9, -1.6, 2.6, 0.0]
    reader = amend.Interpreter("adaptive")
    learner = learners.Gradient(10.0)
    s1 = amend.step(scene, None, {10: c1}, reader, learner)
    s2 = amend.step(scene, s1.plan, {12: c2}, reader, learner)
    assert s2.norm == "adaptive" and s2.belief["mode"] == reader.belief["mode"]
    args = ("step", "--scene", "study-wide", "--norm", "adaptive", "--beta", "10")
    one = run_amend(*args, stdin=json.dumps({"corrections": [{"index": 10, "q": c1}]}))
    two = run_amend(*args, stdin=json.dumps({
        "corrections": [{"index": 12, "q": c2}],
        "plan": one["plan"]["trajectory"],
        "history": one["history"],
        "earlier": one["earlier"],
    }))
    np.testing.assert_array_equal(s1.belief["probabilities"], one["belief"]["probabilities"])
    np.testing.assert_array_equal(s2.belief["probabilities"], two["belief"]["probabilities"])
    np.testing.assert_array_equal(s2.weights, two["weights"])
    np.testing.assert_array_equal(reader.belief["probabilities"], two["belief"]["probabilities"])
    # A fixed norm's step has no belief.
    assert amend.step(scene, None, {10: c1}, "velocity", learners.Gradient(10.0)).belief is None
