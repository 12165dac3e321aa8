"""The learners of the literature, as classes over :class:`amend.Learner`.

``Gradient`` is the paper's update w <- w - beta (phi(xibar) - phi(xi)); ``Kalman`` (Losey and
O'Malley 2018), ``OneFeature`` (Bajcsy et al. 2018), ``Confidence`` (Bobu et al. 2018) and the
passive-aggressive updates ``PassiveAggressive``, ``PassiveAggressiveI`` and
``PassiveAggressiveII`` (Crammer et al. 2006) are the prior art's (docs/LEARNERS.md). ``make(name, beta)`` builds one by its stable name; ``replay(name, beta, history)`` rebuilds
one from the observations of earlier steps (``Step.observed``).
"""

from typing import Optional

from amend._amend import Learner

__all__ = [
    "Learner",
    "Gradient",
    "Kalman",
    "OneFeature",
    "Confidence",
    "PassiveAggressive",
    "PassiveAggressiveI",
    "PassiveAggressiveII",
    "make",
    "replay",
]


class Gradient(Learner):
    """The paper's gradient step: w <- w - beta (phi(xibar) - phi(xi))."""

    def __new__(cls, beta: float, weights=None):
        return super().__new__(cls, "gradient", beta, weights)


class Kalman(Learner):
    """A Gaussian belief over w, updated by a Kalman filter (Losey and O'Malley 2018): prior
    covariance ``prior`` I, observation noise ``noise`` I, process noise ``drift`` I per
    correction (defaults 1, 1, 0; the learner's name then reads ``kalman:prior=P,noise=R,drift=Q``
    with the non-default ones)."""

    def __new__(
        cls,
        beta: float,
        weights=None,
        drift: float = 0.0,
        prior: float = 1.0,
        noise: float = 1.0,
    ):
        settings = f"prior={float(prior)!r},noise={float(noise)!r},drift={float(drift)!r}"
        return super().__new__(cls, f"kalman:{settings}", beta, weights)


class OneFeature(Learner):
    """Only the feature the correction changed most for its range moves (Bajcsy et al. 2018)."""

    def __new__(cls, beta: float, weights=None):
        return super().__new__(cls, "one-feature", beta, weights)


class Confidence(Learner):
    """The step scaled by how well the features explain the correction (Bobu et al. 2018)."""

    def __new__(cls, beta: float, weights=None, threshold: float = 1.0):
        return super().__new__(cls, f"confidence:{float(threshold)!r}", beta, weights)


class PassiveAggressive(Learner):
    """PA: the smallest step after which the correction is preferred (Crammer et al. 2006);
    beta multiplies it (1: the plain rule)."""

    def __new__(cls, beta: float = 1.0, weights=None):
        return super().__new__(cls, "passive-aggressive", beta, weights)


class PassiveAggressiveI(Learner):
    """PA-I: the PA step capped at the aggressiveness C (Crammer et al. 2006)."""

    def __new__(cls, c: float, weights=None):
        return super().__new__(cls, "passive-aggressive-i", c, weights)


class PassiveAggressiveII(Learner):
    """PA-II: the PA step shrunk by 1 / (2C) (Crammer et al. 2006)."""

    def __new__(cls, c: float, weights=None):
        return super().__new__(cls, "passive-aggressive-ii", c, weights)


def make(name: str, beta: float, weights=None) -> Learner:
    """A learner by its stable name: gradient, kalman[:DRIFT or :prior=P,noise=R,drift=Q],
    one-feature, confidence[:TAU],
    passive-aggressive, passive-aggressive-i, passive-aggressive-ii (beta is C for the last
    two)."""
    return Learner(name, beta, weights)


def replay(name: str, beta: float, history, weights=None) -> Learner:
    """A fresh learner (by name, from w_0 = ``weights`` or zeros) that has observed ``history``
    (``Step.observed`` dicts or ``amend.Step`` objects, oldest first): the learner the steps
    left, to the last bit."""
    learner = make(name, beta, weights)
    learner.replay(history)
    return learner
