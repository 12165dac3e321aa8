"""The learners of the literature (docs/LEARNERS.md), as classes over amend.Learner."""

from typing import Iterable, Mapping, Optional, Union

import numpy.typing as npt

from amend import Learner as Learner
from amend import Observed, Step

class Gradient(Learner):
    """The paper's update: w <- w - beta (phi(xibar) - phi(xi))."""

    def __new__(cls, beta: float, weights: Optional[npt.ArrayLike] = None) -> Gradient: ...

class Kalman(Learner):
    """A Gaussian belief over w updated by a Kalman filter (Losey and O'Malley 2018); drift
    is process noise per correction (0: the weights never change)."""

    def __new__(
        cls, beta: float, weights: Optional[npt.ArrayLike] = None, drift: float = 0.0
    ) -> Kalman: ...

class OneFeature(Learner):
    """Only the feature the correction is most about moves (Bajcsy et al. 2018)."""

    def __new__(cls, beta: float, weights: Optional[npt.ArrayLike] = None) -> OneFeature: ...

class Confidence(Learner):
    """The step scaled by the confidence that the features explain the correction (Bobu et
    al. 2018); needs the correction's deformation and the features' scales."""

    def __new__(
        cls, beta: float, weights: Optional[npt.ArrayLike] = None, threshold: float = 1.0
    ) -> Confidence: ...

class PassiveAggressive(Learner):
    """PA: the smallest step after which the correction is preferred (Crammer et al. 2006);
    beta multiplies it (1: the plain rule). Needs the efficiency change."""

    def __new__(cls, beta: float = 1.0, weights: Optional[npt.ArrayLike] = None) -> PassiveAggressive: ...

class PassiveAggressiveI(Learner):
    """PA-I: the PA step capped at the aggressiveness C."""

    def __new__(cls, c: float, weights: Optional[npt.ArrayLike] = None) -> PassiveAggressiveI: ...

class PassiveAggressiveII(Learner):
    """PA-II: the PA step shrunk by 1 / (2C)."""

    def __new__(cls, c: float, weights: Optional[npt.ArrayLike] = None) -> PassiveAggressiveII: ...

def make(name: str, beta: float, weights: Optional[npt.ArrayLike] = None) -> Learner:
    """A learner by its stable name: gradient, kalman[:DRIFT], one-feature, confidence[:TAU],
    passive-aggressive, passive-aggressive-i, passive-aggressive-ii (beta is C for the last
    two)."""

def replay(
    name: str,
    beta: float,
    history: Iterable[Union[Observed, Mapping[str, object], Step]],
    weights: Optional[npt.ArrayLike] = None,
) -> Learner:
    """A fresh learner (by name, from w_0 = ``weights`` or zeros) that has observed
    ``history`` (``Step.observed`` dicts or :class:`amend.Step`, oldest first): bit for bit the
    learner the steps left."""
