"""The learners (the gradient update by hand) and one step of Algorithm 1."""

import numpy as np
import pytest

import amend
from amend import learners


def test_gradient_update_by_hand():
    learner = learners.Gradient(0.5, weights=[1.0, 2.0])
    update = learner.observe([1.0, 0.0], [0.2, 0.4])
    # w <- w - beta (phi(xibar) - phi(xi))
    np.testing.assert_allclose(learner.weights, [1.0 - 0.5 * (0.2 - 1.0), 2.0 - 0.5 * 0.4])
    np.testing.assert_allclose(update["change"], [0.4, -0.2])
    assert update["confidence"] is None and update["feature"] is None
    assert learner.covariance is None and learner.name == "gradient"


def test_learners_by_class_and_name():
    assert isinstance(learners.Kalman(1.0), amend.Learner)
    assert learners.Kalman(1.0).name == "kalman"
    assert learners.Kalman(1.0, drift=0.01).name == "kalman:0.01"
    assert learners.OneFeature(1.0).name == "one-feature"
    assert learners.Confidence(1.0).name == "confidence"
    assert learners.make("confidence:2", 1.0).name == "confidence:2"


def test_kalman_settings():
    # Prior variance 3, noise 2, beta 1, d = -1: K = 3/5, so w = 0.6 and Sigma = 1.2.
    learner = learners.Kalman(1.0, weights=[0.0], prior=3.0, noise=2.0)
    assert learner.name == "kalman:prior=3,noise=2"
    learner.observe([2.0], [1.0])
    np.testing.assert_allclose(learner.weights, [0.6], rtol=0, atol=1e-15)
    np.testing.assert_allclose(learner.covariance, [[1.2]], rtol=0, atol=1e-15)
    assert learners.make("kalman:noise=0.5,drift=0.1", 1.0).name == "kalman:noise=0.5,drift=0.1"
    with pytest.raises(amend.AmendError, match="kalman prior"):
        learners.Kalman(1.0, prior=-1.0)


def test_a_learner_sizes_itself_on_first_use():
    learner = learners.Kalman(0.5)
    assert learner.weights is None and learner.covariance is None
    learner.observe([1.0, 0.0], [0.0, 0.0])
    assert learner.weights.shape == (2,) and learner.covariance.shape == (2, 2)
    copy = learner.copy()
    copy.observe([1.0, 0.0], [0.0, 0.0])
    assert not np.array_equal(copy.weights, learner.weights)
    with pytest.raises(amend.AmendError, match="2 features"):
        learner.observe([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])


def test_confidence_needs_the_geometry():
    learner = learners.Confidence(1.0, weights=[0.0, 0.0])
    with pytest.raises(amend.AmendError):
        learner.observe([1.0, 0.0], [0.0, 0.0])
    np.testing.assert_array_equal(learner.weights, [0.0, 0.0])  # a refusal changes nothing
    update = learner.observe([1.0, 0.0], [0.0, 0.0], deformation=1.0, scales=[1.0, 1.0])
    assert 0.0 <= update["confidence"] <= 1.0


def test_learner_refusals():
    with pytest.raises(amend.AmendError, match="beta"):
        learners.Gradient(-1.0)
    with pytest.raises(amend.AmendError, match="did you mean 'kalman'"):
        learners.make("kalmn", 1.0)
    with pytest.raises(amend.AmendError, match="finite"):
        learners.Gradient(1.0).observe([np.nan], [0.0])


def test_step_is_extrapolate_learn_replan(scene):
    task = amend.Task(scene)
    assert task.feature_names == ["laptop", "over_table", "table"]
    plan = task.plan(np.zeros(3))
    assert plan.status == "converged"
    q = plan.trajectory[10] + np.array([0.0, -0.3, 0.0, 0.2, 0.0, 0.0, 0.0])
    learner = learners.Gradient(100.0)
    s = amend.step(task, plan, {10: q}, "velocity", learner)
    np.testing.assert_allclose(s.corrected, amend.extrapolate(plan.trajectory, {10: q}, "velocity"), atol=1e-15)
    np.testing.assert_allclose(s.phi, task.features(plan.trajectory), rtol=1e-12)
    np.testing.assert_allclose(s.phi_corrected, task.features(s.corrected), rtol=1e-12)
    np.testing.assert_array_equal(s.weights_before, np.zeros(3))
    np.testing.assert_allclose(s.weights, -100.0 * (s.phi_corrected - s.phi), rtol=1e-12)
    np.testing.assert_array_equal(learner.weights, s.weights)
    assert s.plan.status == "converged" and s.features == task.feature_names and s.norm == "velocity"
    assert s.covariance is None


def test_step_from_a_scene_like_the_command_line(scene, run_amend):
    correction = [4.3, 2.6, 0.0, 2.0, -1.6, 2.6, 0.0]
    learner = learners.Kalman(10.0)
    s = amend.step(scene, None, {10: correction}, amend.Norm.velocity(), learner)
    cli = run_amend(
        "step", "--scene", "study-wide", "--norm", "velocity", "--learner", "kalman", "--beta", "10",
        stdin='{"corrections":[{"index":10,"q":[4.3,2.6,0.0,2.0,-1.6,2.6,0.0]}]}',
    )
    np.testing.assert_allclose(s.weights, cli["weights"], rtol=1e-12)
    np.testing.assert_allclose(s.corrected, cli["corrected"]["waypoints"], atol=1e-12)
    np.testing.assert_allclose(s.covariance, cli["covariance"], rtol=1e-12)
    np.testing.assert_allclose(s.covariance_before, cli["covariance_before"], rtol=1e-12)
    np.testing.assert_allclose(s.planned, cli["planned"]["waypoints"], atol=1e-12)
    assert s.ranges is None
    assert s.plan.status == cli["plan"]["status"]["status"]


def test_step_refusals(scene, study_plan):
    task = amend.Task(scene)
    with pytest.raises(amend.AmendError, match="joints"):
        amend.step(task, np.zeros((21, 3)), {10: [0.0] * 3}, "velocity", learners.Gradient(1.0))
    with pytest.raises(amend.AmendError, match="goal|last"):
        amend.step(task, study_plan, {20: study_plan.trajectory[20]}, "velocity", learners.Gradient(1.0))
    with pytest.raises(amend.AmendError, match="weights given, expected 3"):
        amend.step(task, study_plan, {10: study_plan.trajectory[10]}, "velocity", learners.Gradient(1.0, weights=[0.0]))
    with pytest.raises(amend.AmendError, match="amend.Task or an amend.Scene"):
        amend.step("study-wide", None, {10: [0.0] * 7}, "velocity", learners.Gradient(1.0))


def plain(value):
    """A history entry with lists for arrays, as JSON would give it."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value.tolist() if isinstance(value, np.ndarray) else value


@pytest.mark.parametrize("make", [lambda: learners.Kalman(10.0), lambda: learners.Confidence(100.0)])
def test_replaying_the_history_rebuilds_the_learner_bit_for_bit(scene, make):
    task = amend.Task(scene)
    learner = make()
    plan = task.plan(np.zeros(3))
    steps = []
    for k, t in enumerate([6, 10, 14]):
        q = plan.trajectory[t] + np.array([0.0, -0.2, 0.0, 0.15 * (k + 1), 0.0, 0.0, 0.0])
        steps.append(amend.step(task, plan, {t: q}, "velocity", learner))
        plan = steps[-1].plan
    history = [s.observed for s in steps]
    assert {"phi", "phi_corrected"} <= set(history[0])
    np.testing.assert_array_equal(history[0]["phi"], steps[0].phi)
    if learner.name.startswith("confidence"):
        assert history[0]["geometry"]["deformation"] > 0 and history[0]["geometry"]["scales"].shape == (3,)
    else:
        assert history[0].get("geometry") is None
    fresh = make()
    updates = fresh.replay(history)
    np.testing.assert_array_equal(fresh.weights, learner.weights)
    np.testing.assert_array_equal(fresh.weights, steps[-1].weights)
    for u, s in zip(updates, steps):
        np.testing.assert_array_equal(u["change"], s.update["change"])
        assert u["confidence"] == s.update["confidence"]
    if learner.covariance is not None:
        np.testing.assert_array_equal(fresh.covariance, learner.covariance)
    # The same from Step objects, as lists, and by name.
    again = learners.replay(learner.name, learner.beta, steps)
    np.testing.assert_array_equal(again.weights, learner.weights)
    as_lists = [plain(h) for h in history]
    assert isinstance(as_lists[0]["phi"], list)
    np.testing.assert_array_equal(learners.replay(learner.name, learner.beta, as_lists).weights, learner.weights)


def test_replaying_the_command_lines_history(run_amend):
    request = '{"corrections":[{"index":10,"q":[4.3,2.6,0.0,2.0,-1.6,2.6,0.0]}]}'
    first = run_amend(
        "step", "--scene", "study-wide", "--norm", "velocity", "--learner", "confidence", "--beta", "100", stdin=request
    )
    learner = learners.Confidence(100.0)
    learner.replay(first["history"])  # the JSON as printed: lists, geometry included
    np.testing.assert_array_equal(learner.weights, first["weights"])


def test_replay_refusals():
    learner = learners.Gradient(1.0, weights=[0.5, 0.5])
    good = {"phi": [1.0, 0.0], "phi_corrected": [0.0, 0.0]}
    with pytest.raises(amend.AmendError, match=r"history\[1\]: unknown field `phy`, expected"):
        learner.replay([good, {"phy": [1.0, 0.0], "phi_corrected": [0.0, 0.0]}])
    with pytest.raises(amend.AmendError, match=r"history\[1\]: phi has 3 features, the learner 2"):
        learner.replay([good, {"phi": [1.0, 0.0, 0.0], "phi_corrected": [0.0, 0.0, 0.0]}])
    with pytest.raises(amend.AmendError, match=r"history\[0\]\.phi\[1\] is NaN, expected a finite number"):
        learner.replay([{"phi": [1.0, np.nan], "phi_corrected": [0.0, 0.0]}])
    with pytest.raises(amend.AmendError, match=r"history\[0\]: missing field `phi_corrected`"):
        learner.replay([{"phi": [1.0, 0.0]}])
    with pytest.raises(amend.AmendError, match="history must be a list"):
        learner.replay(good)
    np.testing.assert_array_equal(learner.weights, [0.5, 0.5])  # all or nothing
    with pytest.raises(amend.AmendError, match=r"history\[0\].*(deformation|geometry)"):
        learners.Confidence(1.0, weights=[0.0, 0.0]).replay([good])


def test_one_feature_compares_changes_by_range():
    learner = learners.OneFeature(1.0, weights=[0.0, 0.0])
    # Feature 1 changed less, but its range is ten times smaller; a dual-norm scale is not read.
    update = learner.observe([0.0, 0.0], [0.5, 0.1], scales=[1.0, 1e-9], ranges=[1.0, 0.1])
    assert update["feature"] == 1
    np.testing.assert_allclose(update["scores"], [0.5, 1.0], rtol=1e-15)
    np.testing.assert_array_equal(learner.weights, [0.0, -0.1])


def test_passive_aggressive_learners_by_hand():
    # w = 0, d = -0.5, e = 1: the loss is 1 and ||d||^2 = 0.25, so PA steps tau = 4.
    expected = {
        learners.PassiveAggressive(): 4.0,
        learners.PassiveAggressiveI(1.0): 1.0,  # min(C, l / ||d||^2)
        learners.PassiveAggressiveII(1.0): 1.0 / (0.25 + 0.5),  # l / (||d||^2 + 1 / (2C))
    }
    for learner, tau in expected.items():
        update = learner.observe([0.5], [0.0], efficiency_change=1.0)
        assert update["loss"] == 1.0 and update["step_size"] == tau, learner.name
        np.testing.assert_array_equal(learner.weights, [0.5 * tau])
    assert learners.make("passive-aggressive-ii", 2.0).name == "passive-aggressive-ii"
    with pytest.raises(amend.AmendError, match="efficiency_change"):
        learners.PassiveAggressiveI(1.0).observe([0.5], [0.0])


def test_one_feature_steps_replay_with_their_ranges(scene):
    task = amend.Task(scene)
    learner = learners.OneFeature(100.0)
    plan = task.plan(np.zeros(3))
    q = plan.trajectory[10] + np.array([0.0, -0.3, 0.0, 0.2, 0.0, 0.0, 0.0])
    s = amend.step(task, plan, {10: q}, "velocity", learner)
    assert len(s.observed["ranges"]) == 3 and "geometry" not in s.observed
    np.testing.assert_array_equal(s.ranges, s.observed["ranges"])
    np.testing.assert_array_equal(s.planned, plan.trajectory)
    assert s.covariance_before is None and s.covariance is None
    fresh = learners.replay("one-feature", 100.0, [s.observed])
    np.testing.assert_array_equal(fresh.weights, learner.weights)
