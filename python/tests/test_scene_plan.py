"""Scenes, features against `amend features --json`, and planning the study task."""

import json

import numpy as np
import pytest

import amend
from conftest import STUDY_WEIGHTS


def test_builtin_and_file_scenes_agree(scene):
    from conftest import REPO

    loaded = amend.Scene.load(str(REPO / "scenes" / "study_wide.toml"))
    assert loaded.feature_names == scene.feature_names
    np.testing.assert_array_equal(loaded.start, scene.start)
    assert scene.start.shape == (7,) and "table" in scene.feature_names
    assert "study-wide" in amend.Scene.builtin_names()


def test_features_match_the_command_line(scene, study_plan, run_amend, tmp_path):
    xi = study_plan.trajectory
    path = tmp_path / "xi.json"
    path.write_text(json.dumps({"waypoints": xi.tolist()}))
    expected = run_amend("features", "--scene", "study-wide", "--trajectory", str(path), "--json")
    values = scene.features(xi)
    assert list(values) == [f["name"] for f in expected["features"]]
    for f in expected["features"]:
        assert values[f["name"]] == pytest.approx(f["value"], rel=1e-12, abs=1e-15)


def test_feature_gradients_are_derivatives(scene, study_plan):
    xi = study_plan.trajectory.copy()
    values, gradients = scene.features(xi, gradients=True)
    assert set(gradients) == set(values)
    h = 1e-6
    t, j = 10, 2
    up, down = xi.copy(), xi.copy()
    up[t, j] += h
    down[t, j] -= h
    for name, g in gradients.items():
        assert g.shape == xi.shape
        fd = (scene.features(up)[name] - scene.features(down)[name]) / (2 * h)
        assert g[t, j] == pytest.approx(fd, rel=1e-4, abs=1e-6), name


def test_the_study_task_converges(scene, study_plan, run_amend):
    assert study_plan.status == "converged" and study_plan.converged
    assert study_plan.trajectory.shape == (21, 7)
    np.testing.assert_allclose(study_plan.trajectory[0], scene.start)
    np.testing.assert_allclose(study_plan.trajectory[-1], scene.goal)
    assert study_plan.time > 0 and study_plan.iterations > 0
    weights = ",".join(f"{k}={v}" for k, v in STUDY_WEIGHTS.items())
    cli = run_amend("plan", "--scene", "study-wide", "--weights", weights, "--json")
    assert cli["status"]["status"] == "converged"
    np.testing.assert_allclose(study_plan.trajectory, cli["trajectory"]["waypoints"], atol=1e-12)
    assert study_plan.cost == pytest.approx(cli["cost"]["total"], rel=1e-12)


def test_plan_options(scene, study_plan):
    timed = amend.plan(scene, STUDY_WEIGHTS, waypoints=11, restarts=0, duration=10.0)
    assert timed.trajectory.shape == (11, 7) and timed.status == "converged"
    warm = amend.plan(scene, STUDY_WEIGHTS, init=study_plan.trajectory, restarts=0)
    assert warm.status == "converged"
    weights = np.array([STUDY_WEIGHTS.get(n, 0.0) for n in scene.feature_names])
    by_array = amend.plan(scene, weights)
    np.testing.assert_array_equal(by_array.trajectory, study_plan.trajectory)


def test_plan_refusals(scene):
    with pytest.raises(amend.AmendError, match="unknown feature 'tabel'"):
        amend.plan(scene, {"tabel": 1.0})
    with pytest.raises(amend.AmendError, match="finite"):
        amend.plan(scene, {"table": float("nan")})
    with pytest.raises(amend.AmendError, match="expected 5"):
        amend.plan(scene, [1.0, 2.0])
    with pytest.raises(amend.AmendError, match="at least 3"):
        amend.plan(scene, {}, waypoints=2)
    with pytest.raises(amend.AmendError, match="study-wide"):
        amend.Scene.builtin("study_wid")
    with pytest.raises(amend.AmendError):
        amend.Scene.load("/nonexistent.toml")


# Both planner methods reach the study task's optimum: the same cost to 1e-3 relative, and
# trajectories within 0.05 rad of each other at every waypoint and joint.
METHOD_COST_RTOL = 1e-3
METHOD_TRAJECTORY_ATOL = 0.05


@pytest.mark.parametrize("method", ["penalty-gauss-newton", "trust-region-qp"])
def test_every_planner_method_reaches_the_same_optimum(scene, study_plan, method):
    p = amend.plan(scene, STUDY_WEIGHTS, method=method)
    assert p.status == "converged"
    assert p.cost == pytest.approx(study_plan.cost, rel=METHOD_COST_RTOL)
    np.testing.assert_allclose(p.trajectory, study_plan.trajectory, atol=METHOD_TRAJECTORY_ATOL)
    task = amend.Task(scene, method=method)
    assert task.method == method
    w = task.truth
    own = task.plan(w)
    other = amend.Task(scene).plan(w, method=method)  # the default task, this method for one call
    np.testing.assert_array_equal(own.trajectory, other.trajectory)
    assert own.cost == pytest.approx(amend.Task(scene).plan(w).cost, rel=METHOD_COST_RTOL)


def test_the_default_method_is_the_command_lines(scene, study_plan, run_amend):
    weights = ",".join(f"{k}={v}" for k, v in STUDY_WEIGHTS.items())
    cli = run_amend("plan", "--scene", "study-wide", "--weights", weights, "--method", "trust-region-qp", "--json")
    qp = amend.plan(scene, STUDY_WEIGHTS, method="trust-region-qp")
    np.testing.assert_allclose(qp.trajectory, cli["trajectory"]["waypoints"], atol=1e-12)
    assert amend.plan(scene, STUDY_WEIGHTS, method="penalty-gauss-newton").cost == study_plan.cost


@pytest.mark.parametrize("bad", ["qp", "trust_region_qp", "", "Penalty-Gauss-Newton"])
def test_a_bad_method_names_the_value_and_the_choices(scene, bad):
    choices = "expected one of: penalty-gauss-newton, trust-region-qp"
    with pytest.raises(amend.AmendError, match=f"method '{bad}' is not a planner method, {choices}"):
        amend.plan(scene, STUDY_WEIGHTS, method=bad)
    with pytest.raises(amend.AmendError, match=choices):
        amend.Task(scene, method=bad)
    with pytest.raises(amend.AmendError, match=choices):
        amend.Task(scene).plan(np.zeros(3), method=bad)


def test_repeated_plans_reuse_the_scenes_task(scene, study_plan):
    # The task built for these settings is kept in the scene: the same answer every time, and
    # other settings (here lambda) get theirs.
    for _ in range(3):
        again = amend.plan(scene, STUDY_WEIGHTS)
        np.testing.assert_array_equal(again.trajectory, study_plan.trajectory)
    smoother = amend.plan(scene, STUDY_WEIGHTS, smoothness=3.0)
    assert smoother.status == "converged" and smoother.smoothness != study_plan.smoothness
    with pytest.raises(amend.AmendError, match="margin is -1"):
        amend.plan(scene, STUDY_WEIGHTS, margin=-1.0)
    np.testing.assert_array_equal(amend.plan(scene, STUDY_WEIGHTS).trajectory, study_plan.trajectory)
