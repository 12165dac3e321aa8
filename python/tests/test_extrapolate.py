"""Extrapolation and propagation against the dense KKT solve (kkt.py)."""

import numpy as np
import pytest

import amend
import kkt


@pytest.mark.parametrize(
    "norm, metric",
    [("euclidean", kkt.euclidean), ("velocity", kkt.velocity), (amend.Norm.velocity(), kkt.velocity)],
)
@pytest.mark.parametrize("free_goal", [False, True])
def test_matches_the_kkt_solution(norm, metric, free_goal, rng):
    n, dof = 41, 7
    xi = rng.normal(size=(n, dof))
    corrections = {10: rng.normal(size=dof), 25: rng.normal(size=dof)}
    if free_goal:
        corrections[n - 1] = rng.normal(size=dof)
    xibar = amend.extrapolate(xi, corrections, norm, free_goal=free_goal)
    expected = kkt.solve(metric(n), xi, corrections, free_goal)
    assert xibar.shape == (n, dof) and xibar.dtype == np.float64
    np.testing.assert_allclose(xibar, expected, atol=1e-10)


def test_rbf_matches_the_kkt_solution(rng):
    n, dof = 21, 3
    xi = rng.normal(size=(n, dof))
    corrections = [(10, rng.normal(size=dof))]
    xibar = amend.extrapolate(xi, corrections, amend.Norm.rbf(2.0))
    np.testing.assert_allclose(xibar, kkt.solve(kkt.rbf_metric(n, 2.0), xi, dict(corrections)), atol=1e-8)
    np.testing.assert_array_equal(xibar, amend.extrapolate(xi, corrections, "rbf:2"))


def test_custom_matrix_and_kernel_match(rng):
    n, dof = 15, 2
    m = rng.normal(size=(n, n))
    a = m @ m.T + n * np.eye(n)
    xi = rng.normal(size=(n, dof))
    corrections = {4: [1.0, -1.0], 9: [0.5, 0.0]}
    expected = kkt.solve(a, xi, corrections)
    np.testing.assert_allclose(amend.extrapolate(xi, corrections, amend.Norm.custom_matrix(a)), expected, atol=1e-9)
    np.testing.assert_allclose(
        amend.extrapolate(xi, corrections, amend.Norm.custom_kernel(np.linalg.inv(a))), expected, atol=1e-8
    )


def test_the_velocity_tent():
    xibar = amend.extrapolate(np.zeros((5, 1)), {2: [1.0]})  # velocity is the default
    np.testing.assert_allclose(xibar[:, 0], [0.0, 0.5, 1.0, 0.5, 0.0], atol=1e-15)


def test_many_is_each_one(rng):
    xi = rng.normal(size=(21, 7))
    sets = [{5: rng.normal(size=7)}, [(10, rng.normal(size=7)), (15, rng.normal(size=7))]]
    many = amend.extrapolate_many(xi, sets, "rbf:3")
    assert many.shape == (2, 21, 7)
    for k, c in enumerate(sets):
        np.testing.assert_array_equal(many[k], amend.extrapolate(xi, c, "rbf:3"))


def test_propagation_profiles():
    tent = amend.propagation("velocity", 5, 1)
    np.testing.assert_allclose(tent, [0.0, 1.0, 2 / 3, 1 / 3, 0.0], atol=1e-15)
    for norm in ["euclidean", "velocity", "acceleration", "jerk", "rbf:3", amend.Norm.rbf(1.5)]:
        p = amend.propagation(norm, 21, 10)
        assert p.shape == (21,) and p[10] == 1.0 and p[0] == 0.0 and p[20] == 0.0
    free = amend.propagation("velocity", 21, 10, free_goal=True)
    assert free[20] > 0.0


def test_a_correction_of_the_goal_says_how_to_free_it():
    for call in [
        lambda: amend.extrapolate(np.zeros((5, 1)), {4: [1.0]}),
        lambda: amend.propagation("velocity", 5, 4),
    ]:
        with pytest.raises(amend.AmendError, match=r"goal is fixed.*free_goal=True"):
            call()
    np.testing.assert_allclose(amend.extrapolate(np.zeros((5, 1)), {4: [1.0]}, free_goal=True)[4], [1.0])


def test_inputs_that_convert(rng):
    xi = rng.normal(size=(21, 14))
    c = {7: np.arange(7.0)}
    view = xi[:, ::2]  # not contiguous
    assert not view.flags.c_contiguous
    np.testing.assert_array_equal(amend.extrapolate(view, c), amend.extrapolate(view.copy(), c))
    fortran = np.asfortranarray(xi[:, :7])
    np.testing.assert_array_equal(amend.extrapolate(fortran, c), amend.extrapolate(xi[:, :7].copy(), c))
    ints = np.zeros((5, 2), dtype=np.int32)
    lists = [[0, 0]] * 5
    np.testing.assert_array_equal(amend.extrapolate(ints, {2: [1, 1]}), amend.extrapolate(lists, [(2, (1, 1))]))
    f32 = np.zeros((5, 2), dtype=np.float32)
    assert amend.extrapolate(f32, {2: [1, 1]}).dtype == np.float64


def test_norm_objects():
    assert str(amend.Norm.rbf(3.0)) == "rbf:3" == amend.Norm("rbf:3").name
    assert amend.Norm.velocity() == amend.Norm("velocity")
    assert repr(amend.Norm.euclidean()) == "Norm('euclidean')"
