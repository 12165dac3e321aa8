//! The adaptive interpretation's belief over candidate norms, learned from the person's own
//! corrections.
//!
//! Each correction is a point the person's intended trajectory xi* passes through. Read as a
//! Gaussian process, a norm A is a prior over how xi* departs from the robot's trajectory: the
//! deviation of every joint, xi*_j - xi_ref,j, is drawn from N(0, s^2 K) with K = A^{-1}
//! conditioned on the pinned start (and goal), of unknown amplitude s; the min-norm
//! extrapolation of the paper is this prior's posterior mean. The belief is Bayesian model
//! comparison between the candidates' priors given every corrected point so far:
//!
//! ```text
//! r_j = (q_s[j] - xi_ref(i_s)[j])_s        the corrected points' deviations, joint j
//! K_S = K[S, S] / mean(diag K[F, F]) + eta I     S the corrected waypoints, F the free ones
//!                                              (not the pinned start and goal), eta the noise ratio
//! p(r | k, eta) ~ |K_S|^{-D/2} (sum_j r_j^T K_S^{-1} r_j)^{-N/2}  N = D |S|
//! p(r | k) = mean over eta in {1e-4, 1e-3, 1e-2, 1e-1} of p(r | k, eta)
//! P(k | corrections) ~ p(r | k)                                    (uniform prior)
//! ```
//!
//! The amplitude s is integrated out under the scale-free (Jeffreys) prior p(s) ~ 1/s, so no
//! noise level in radians is chosen and the rule is invariant to the joints' units. eta says
//! how far a corrected configuration may miss xi*, relative to the deviation itself; it is not
//! chosen either but averaged over a log grid (a uniform prior on four decades). It also keeps
//! the comparison well-posed when two corrections sit close together under a wide kernel. xi_ref is the trajectory the first correction was given on (the one the person first
//! saw): every later correction is a point of the same deviation field, whatever the robot
//! planned in between. With one corrected waypoint the evidence of every candidate is equal
//! (only the amplitude is learned), so the belief starts at the prior.
//!
//! The interpretation is the belief's mixture of the candidates' readings, xibar = sum_k P(k)
//! xibar_k: the posterior mean of the intended trajectory, the Bayes choice under squared
//! error; it meets every constraint because each xibar_k does and the weights sum to 1, and it
//! moves smoothly as the evidence shifts rather than jumping between norms. Candidate k's
//! reading xibar_k is its extrapolation of the robot's trajectory through every point
//! corrected so far (each waypoint at its latest correction), not the latest correction
//! alone: each of them is a point of xi*, the evidence the belief itself is computed from. A
//! wide kernel may be unable to pin two nearby points at once (the extrapolation refuses a
//! kernel system it cannot solve accurately); it then lets go of the earlier points, oldest
//! first, until it can, and the latest correction is always kept.
//!
//! A person may also be asked which of two candidates' readings of a correction they
//! meant ([`Belief::prefer`]). The answer is a pairwise comparison observed with a stated
//! reliability r in (0.5, 1): a person who meant candidate k picks it with probability r when
//! it is shown against another, and either of the two with probability 1/2 when k is neither.
//! The answer "a over b" is then the likelihood
//!
//! ```text
//! P(a chosen over b | k) = r (k = a),  1 - r (k = b),  1/2 (any other k)
//! ```
//!
//! kept, up to the shared constant ln 1/2, as ln 2r added to a's log weight and ln 2(1 - r) to
//! b's, the others' unchanged. Answers multiply into the posterior beside the corrections'
//! evidence (P(k) ~ p(r | k) prod P(answer | k)); they do not change [`Belief::log_evidence`],
//! which stays the corrections' alone, and later corrections keep them.

use std::collections::BTreeMap;

use nalgebra::DMatrix;

use crate::constraints::{Correction, Goal};
use crate::error::{Error, Result};
use crate::extrapolate::extrapolate;
use crate::norm::{DenseForm, InnerProduct, Norm};
use crate::trajectory::Trajectory;

/// The grid of eta, the corrections' noise variance as a fraction of the deviation's average
/// variance, over which the evidence is averaged (uniform prior on log eta).
pub const NOISE_RATIOS: [f64; 4] = [1e-4, 1e-3, 1e-2, 1e-1];

/// The candidates an adaptive interpretation weighs when none are named: the paper's norms
/// (Euclidean, velocity, the Gaussian kernels of widths 1, 3 and 5) plus acceleration, the
/// default norm list of `amend sim`.
pub fn default_candidates() -> Vec<Norm> {
    vec![
        Norm::euclidean(),
        Norm::velocity(),
        Norm::FiniteDifference(crate::FiniteDifference::ACCELERATION),
        Norm::rbf(1.0).expect("sigma > 0"),
        Norm::rbf(3.0).expect("sigma > 0"),
        Norm::rbf(5.0).expect("sigma > 0"),
    ]
}

/// A belief over candidate norms, from the corrections seen so far.
///
/// # Examples
/// Corrections that follow a smooth, wide deviation make the belief prefer the wide kernel:
/// ```
/// use amend_core::{Belief, Correction, Goal, Norm, Trajectory};
/// let mut belief = Belief::new(vec![Norm::euclidean(), Norm::rbf(3.0).unwrap()]).unwrap();
/// let xi = Trajectory::new(vec![vec![0.0]; 21]).unwrap();
/// // The person wants the bump sin(pi t / 20); they correct waypoint 10 first,
/// let bump = |t: usize| (std::f64::consts::PI * t as f64 / 20.0).sin();
/// let now = belief.interpret(&xi, &[Correction::new(10, vec![bump(10)])], Goal::Fixed).unwrap();
/// assert_eq!(belief.probabilities(), vec![0.5, 0.5]); // one point: no evidence of shape
/// // then four more waypoints, one at a time:
/// let mut now = now;
/// for t in [6, 14, 3, 17] {
///     now = belief.interpret(&now, &[Correction::new(t, vec![bump(t)])], Goal::Fixed).unwrap();
/// }
/// assert!(belief.probabilities()[1] > 0.9, "{:?}", belief.probabilities());
/// assert_eq!(belief.mode(), &Norm::rbf(3.0).unwrap());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Belief {
    candidates: Vec<Norm>,
    /// What the first correction fixed: the reference trajectory, the goal rule, and each
    /// candidate's prior covariance K of the free waypoints (n x n, zero on pinned ends).
    seen: Option<Seen>,
    /// The latest corrected configuration of every waypoint corrected so far.
    points: BTreeMap<usize, Vec<f64>>,
    /// The keys of `points`, oldest correction first (a waypoint corrected again moves last).
    order: Vec<usize>,
    /// log p(r | k), up to a constant shared by all candidates (0 before any evidence).
    log_evidence: Vec<f64>,
    /// The log likelihood of the person's answers ([`Belief::prefer`]) under each candidate,
    /// up to a shared constant (0 before any answer).
    log_answers: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
struct Seen {
    reference: Trajectory,
    goal: Goal,
    covariances: Vec<DMatrix<f64>>,
}

impl Belief {
    /// A uniform belief over `candidates` (at least one, none twice).
    pub fn new(candidates: Vec<Norm>) -> Result<Self> {
        if candidates.is_empty() {
            return Err(Error::NoCandidates);
        }
        for (i, a) in candidates.iter().enumerate() {
            if let Some(j) = candidates[..i].iter().position(|b| b == a) {
                return Err(Error::DuplicateCandidate {
                    norm: a.to_string(),
                    first: j,
                    second: i,
                });
            }
        }
        let k = candidates.len();
        Ok(Self {
            candidates,
            seen: None,
            points: BTreeMap::new(),
            order: Vec::new(),
            log_evidence: vec![0.0; k],
            log_answers: vec![0.0; k],
        })
    }

    /// The candidate norms, in the order of [`Belief::probabilities`].
    pub fn candidates(&self) -> &[Norm] {
        &self.candidates
    }

    /// log p(corrections | k) for every candidate, up to one shared constant (all 0 while
    /// there is no evidence).
    pub fn log_evidence(&self) -> &[f64] {
        &self.log_evidence
    }

    /// The waypoints corrected so far, each with its latest corrected configuration.
    pub fn points(&self) -> &BTreeMap<usize, Vec<f64>> {
        &self.points
    }

    /// P(k | corrections, answers) for every candidate (uniform before any evidence).
    pub fn probabilities(&self) -> Vec<f64> {
        let log_posterior: Vec<f64> = self
            .log_evidence
            .iter()
            .zip(&self.log_answers)
            .map(|(e, a)| e + a)
            .collect();
        let top = log_posterior
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let unnormalised: Vec<f64> = log_posterior.iter().map(|l| (l - top).exp()).collect();
        let total: f64 = unnormalised.iter().sum();
        unnormalised.iter().map(|u| u / total).collect()
    }

    /// The most probable candidate (the first of equals).
    pub fn mode(&self) -> &Norm {
        let p = self.probabilities();
        let best = (0..p.len()).fold(0, |best, k| if p[k] > p[best] { k } else { best });
        &self.candidates[best]
    }

    /// Records the person's answer to "which of these two did you mean?": candidate `chosen`
    /// over candidate `over`, an answer that is right with probability `reliability` (in
    /// (0.5, 1); see the module's documentation for the likelihood). A refused answer (an
    /// index out of range, the same candidate twice, a reliability outside (0.5, 1)) changes
    /// nothing.
    ///
    /// # Examples
    /// ```
    /// use amend_core::{Belief, Norm};
    /// let mut belief = Belief::new(vec![Norm::euclidean(), Norm::velocity()]).unwrap();
    /// belief.prefer(1, 0, 0.9).unwrap();
    /// let p = belief.probabilities();
    /// assert!((p[1] - 0.9).abs() < 1e-12, "{p:?}"); // from 1/2 each: 0.9 / (0.9 + 0.1)
    /// assert!(belief.prefer(1, 1, 0.9).is_err());
    /// ```
    pub fn prefer(&mut self, chosen: usize, over: usize, reliability: f64) -> Result<()> {
        let k = self.candidates.len();
        for (what, index) in [("chosen", chosen), ("over", over)] {
            if index >= k {
                return Err(Error::InvalidSetting {
                    what: format!("{what} (an index into the belief's {k} candidates)"),
                    value: index as f64,
                    expected: "an index below the number of candidates",
                });
            }
        }
        if chosen == over {
            return Err(Error::InvalidSetting {
                what: "over (the candidate not chosen)".into(),
                value: over as f64,
                expected: "another candidate than the chosen one",
            });
        }
        if !(reliability > 0.5 && reliability < 1.0) {
            return Err(Error::InvalidSetting {
                what: "the answer's reliability".into(),
                value: reliability,
                expected: "a probability in (0.5, 1): above chance, below certainty",
            });
        }
        self.log_answers[chosen] += (2.0 * reliability).ln();
        self.log_answers[over] += (2.0 * (1.0 - reliability)).ln();
        Ok(())
    }

    /// Adds the corrections of `xi` to the evidence, then reads `xi` under every candidate
    /// (through every point corrected so far: [`Belief::reading`]) and returns the belief's
    /// mixture of those readings. Refused corrections (or a trajectory of another shape, or
    /// another goal rule, than the first) change nothing.
    pub fn interpret(
        &mut self,
        xi: &Trajectory,
        corrections: &[Correction],
        goal: Goal,
    ) -> Result<Trajectory> {
        // As a fixed norm refuses it: a reading needs at least one new correction.
        if corrections.is_empty() {
            return Err(Error::NoCorrections);
        }
        let seen = match &self.seen {
            Some(seen) => {
                let (n, dof) = (seen.reference.len(), seen.reference.dof());
                if (xi.len(), xi.dof()) != (n, dof) {
                    return Err(Error::BeliefShape {
                        n: xi.len(),
                        dof: xi.dof(),
                        expected_n: n,
                        expected_dof: dof,
                    });
                }
                if goal != seen.goal {
                    return Err(Error::BeliefGoal {
                        goal: format!("{goal:?}").to_lowercase(),
                        expected: format!("{:?}", seen.goal).to_lowercase(),
                    });
                }
                seen.clone()
            }
            None => {
                let covariances = self
                    .candidates
                    .iter()
                    .map(|norm| free_covariance(norm, xi.len(), goal))
                    .collect::<Result<Vec<_>>>()?;
                // Names that differ can name one inner product at this length (a width given
                // in waypoints and one in percent): the evidence could never separate them.
                for (a, ka) in covariances.iter().enumerate() {
                    for (b, kb) in covariances.iter().enumerate().skip(a + 1) {
                        if (ka - kb).abs().max() <= 1e-12 * ka.abs().max() {
                            return Err(Error::SameCandidates {
                                first: self.candidates[a].to_string(),
                                second: self.candidates[b].to_string(),
                                n: xi.len(),
                            });
                        }
                    }
                }
                Seen {
                    reference: xi.clone(),
                    goal,
                    covariances,
                }
            }
        };
        let mut points = self.points.clone();
        let mut order = self.order.clone();
        for c in corrections {
            points.insert(c.index, c.q.clone());
            order.retain(|&i| i != c.index);
            order.push(c.index);
        }
        // Read first: a bad correction is refused by the extrapolation before it is evidence.
        let earlier = earlier_points(&order, &points, corrections);
        let predictions = self
            .candidates
            .iter()
            .map(|norm| read_through(norm, xi, &earlier, corrections, goal))
            .collect::<Result<Vec<_>>>()?;
        let log_evidence = seen
            .covariances
            .iter()
            .map(|k| log_evidence(k, &seen.reference, &points))
            .collect::<Vec<_>>();

        self.seen = Some(seen);
        self.points = points;
        self.order = order;
        self.log_evidence = log_evidence;
        let p = self.probabilities();
        let mut mixture = vec![0.0; xi.as_flat().len()];
        for (weight, guess) in p.iter().zip(&predictions) {
            for (m, v) in mixture.iter_mut().zip(guess.as_flat()) {
                *m += weight * v;
            }
        }
        let mut mixed = Trajectory::from_flat(xi.len(), xi.dof(), mixture)?;
        // The pinned waypoints are exact in every candidate; keep them exact in the mixture
        // (a weighted sum of equal values can round).
        for c in corrections {
            mixed.set_waypoint(c.index, &c.q)?;
        }
        mixed.set_waypoint(0, xi.start())?;
        if goal == Goal::Fixed {
            mixed.set_waypoint(xi.last_index(), xi.goal())?;
        }
        Ok(mixed)
    }

    /// Candidate `k`'s reading of `xi`: its extrapolation through `latest`, the corrections
    /// this belief has just taken as evidence (always kept), and every earlier corrected
    /// point, each waypoint at its latest configuration (the module's documentation says
    /// why), letting go of the earliest of those while the candidate's kernel system is too
    /// ill-conditioned to pin them all. What [`Belief::interpret`] mixes, and what a person
    /// asked which reading they meant is shown.
    pub fn reading(
        &self,
        k: usize,
        xi: &Trajectory,
        latest: &[Correction],
        goal: Goal,
    ) -> Result<Trajectory> {
        let Some(norm) = self.candidates.get(k) else {
            return Err(Error::InvalidSetting {
                what: format!(
                    "k (an index into the belief's {} candidates)",
                    self.candidates.len()
                ),
                value: k as f64,
                expected: "an index below the number of candidates",
            });
        };
        let earlier = earlier_points(&self.order, &self.points, latest);
        read_through(norm, xi, &earlier, latest, goal)
    }
}

/// The corrected points of `order` (oldest first) other than the waypoints of `latest`, each
/// at its configuration in `points`.
fn earlier_points(
    order: &[usize],
    points: &BTreeMap<usize, Vec<f64>>,
    latest: &[Correction],
) -> Vec<Correction> {
    order
        .iter()
        .filter(|&&i| latest.iter().all(|c| c.index != i))
        .map(|&i| Correction::new(i, points[&i].clone()))
        .collect()
}

/// `norm`'s extrapolation of `xi` through `latest` and `earlier` (oldest first), letting go of
/// the oldest earlier points while the kernel system is too ill-conditioned to pin them all;
/// the pinned points exactly where they were put (xi + P (q - xi) can round).
fn read_through(
    norm: &Norm,
    xi: &Trajectory,
    earlier: &[Correction],
    latest: &[Correction],
    goal: Goal,
) -> Result<Trajectory> {
    let pin = |mut read: Trajectory, pinned: &[Correction]| -> Result<Trajectory> {
        for c in pinned {
            read.set_waypoint(c.index, &c.q)?;
        }
        Ok(read)
    };
    for first in 0..earlier.len() {
        let mut pinned = earlier[first..].to_vec();
        pinned.extend_from_slice(latest);
        match extrapolate(xi, &pinned, norm, goal) {
            Err(Error::IllConditionedKernel { .. }) => continue,
            answer => return pin(answer?, &pinned),
        }
    }
    pin(extrapolate(xi, latest, norm, goal)?, latest)
}

/// K: the prior covariance of the waypoints that are not pinned ends, A^{-1} conditioned on
/// the start (and the goal, when fixed) staying put; rows and columns of the pinned ends 0.
/// A metric gives it as (A[F, F])^{-1}; a kernel G as G[F, F] - G[F, E] G[E, E]^{-1} G[E, F].
fn free_covariance(norm: &Norm, n: usize, goal: Goal) -> Result<DMatrix<f64>> {
    let free: Vec<usize> = match goal {
        Goal::Fixed => (1..n - 1).collect(),
        Goal::Free => (1..n).collect(),
    };
    let ends: Vec<usize> = match goal {
        Goal::Fixed => vec![0, n - 1],
        Goal::Free => vec![0],
    };
    let pick = |m: &DMatrix<f64>, rows: &[usize], cols: &[usize]| {
        DMatrix::from_fn(rows.len(), cols.len(), |i, j| m[(rows[i], cols[j])])
    };
    let singular = || Error::FactorisationFailed {
        norm: norm.to_string(),
        indices: ends.clone(),
        row: 0,
        pivot: 0.0,
    };
    let k_free = match norm.dense(n)? {
        DenseForm::Metric(a) => pick(&a, &free, &free)
            .cholesky()
            .ok_or_else(singular)?
            .inverse(),
        DenseForm::Kernel(g) => {
            let g_ee = pick(&g, &ends, &ends).cholesky().ok_or_else(singular)?;
            let g_fe = pick(&g, &free, &ends);
            pick(&g, &free, &free) - &g_fe * g_ee.solve(&g_fe.transpose())
        }
    };
    let mut k = DMatrix::zeros(n, n);
    for (a, &i) in free.iter().enumerate() {
        for (b, &j) in free.iter().enumerate() {
            k[(i, j)] = k_free[(a, b)];
        }
    }
    Ok(k)
}

/// log p(r | k) up to a constant shared by all candidates, for the deviations of `points` from
/// `reference` under the prior covariance `k` (see the module's documentation); 0 with fewer
/// than two corrected waypoints, or no deviation at all, where no candidate is favoured.
fn log_evidence(
    k: &DMatrix<f64>,
    reference: &Trajectory,
    points: &BTreeMap<usize, Vec<f64>>,
) -> f64 {
    let indices: Vec<usize> = points.keys().copied().collect();
    let m = indices.len();
    if m < 2 {
        return 0.0;
    }
    let free: Vec<f64> = (0..k.nrows())
        .map(|i| k[(i, i)])
        .filter(|&v| v > 0.0)
        .collect();
    let scale = free.iter().sum::<f64>() / free.len() as f64;
    let dof = reference.dof();
    let deviations: Vec<nalgebra::DVector<f64>> = (0..dof)
        .map(|j| {
            nalgebra::DVector::from_fn(m, |a, _| {
                points[&indices[a]][j] - reference.waypoint(indices[a])[j]
            })
        })
        .collect();
    let scored = (dof * m) as f64;
    let per_ratio: Vec<f64> = NOISE_RATIOS
        .iter()
        .map(|&eta| {
            let k_s = DMatrix::from_fn(m, m, |a, b| {
                k[(indices[a], indices[b])] / scale + if a == b { eta } else { 0.0 }
            });
            let Some(cholesky) = k_s.cholesky() else {
                return f64::NEG_INFINITY;
            };
            let log_det: f64 = 2.0 * cholesky.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
            let quadratic: f64 = deviations.iter().map(|r| r.dot(&cholesky.solve(r))).sum();
            -(dof as f64) / 2.0 * log_det - scored / 2.0 * quadratic.ln()
        })
        .collect();
    let deviated = deviations.iter().any(|r| r.iter().any(|&v| v != 0.0));
    if !deviated {
        return 0.0;
    }
    let top = per_ratio.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    top + (per_ratio.iter().map(|l| (l - top).exp()).sum::<f64>() / per_ratio.len() as f64).ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize, dof: usize) -> Trajectory {
        Trajectory::new(vec![vec![0.0; dof]; n]).unwrap()
    }

    /// The update against a hand computation: two candidates, two joints, two corrected
    /// waypoints of a 5-waypoint trajectory.
    #[test]
    fn belief_update_by_hand() {
        let mut belief = Belief::new(vec![Norm::euclidean(), Norm::velocity()]).unwrap();
        let xi = line(5, 2);
        let first = belief
            .interpret(&xi, &[Correction::new(1, vec![0.4, 0.9])], Goal::Fixed)
            .unwrap();
        assert_eq!(belief.probabilities(), vec![0.5, 0.5]);
        // Uniform: the mixture of the spike (Euclidean) and the velocity tent 0, 1, 2/3, 1/3, 0.
        for (got, expected) in first.waypoint(2).iter().zip([0.4 / 3.0, 0.3]) {
            assert!((got - expected).abs() < 1e-15, "{got} vs {expected}");
        }
        belief
            .interpret(&first, &[Correction::new(3, vec![0.2, 0.5])], Goal::Fixed)
            .unwrap();
        // Deviations from the first trajectory (all zero): joint 0 (0.4, 0.2), joint 1 (0.9, 0.5).
        let r = [[0.4, 0.2], [0.9, 0.5]];
        // log p = -(D/2) ln det K_S - (N/2) ln sum_j r_j^T K_S^{-1} r_j, D = 2, N = 4, for
        // K_S = [[a, b], [b, a]] + eta I, averaged over the eta grid.
        let log_p = |a: f64, b: f64| {
            let mean: f64 = NOISE_RATIOS
                .iter()
                .map(|eta| {
                    let a = a + eta;
                    let det = a * a - b * b;
                    let q: f64 = r
                        .iter()
                        .map(|r| (a * r[0] * r[0] - 2.0 * b * r[0] * r[1] + a * r[1] * r[1]) / det)
                        .sum();
                    (-det.ln() - 2.0 * q.ln()).exp()
                })
                .sum::<f64>()
                / 4.0;
            mean.ln()
        };
        // Euclidean: K = I on the interior, its mean diagonal 1.
        let euclidean = log_p(1.0, 0.0);
        // Velocity: A[F, F] = tridiag(-1, 2, -1) of size 3, whose inverse is
        // [[3, 2, 1], [2, 4, 2], [1, 2, 3]] / 4, mean diagonal 10/12; waypoints 1 and 3 are its
        // rows 0 and 2: [[3/4, 1/4], [1/4, 3/4]] / (10/12) = [[0.9, 0.3], [0.3, 0.9]].
        let velocity = log_p(0.9, 0.3);
        let got = belief.log_evidence();
        assert!(
            (got[1] - got[0] - (velocity - euclidean)).abs() < 1e-12,
            "{got:?} vs {euclidean}, {velocity}"
        );
        let expected_velocity = 1.0 / (1.0 + (euclidean - velocity).exp());
        let p = belief.probabilities();
        assert!((p[1] - expected_velocity).abs() < 1e-12, "{p:?}");
        assert!((p[0] + p[1] - 1.0).abs() < 1e-15);
    }

    /// Answers against a hand computation: three candidates, two answers, then corrections.
    #[test]
    fn answers_by_hand() {
        let candidates = vec![Norm::euclidean(), Norm::velocity(), Norm::rbf(3.0).unwrap()];
        let mut belief = Belief::new(candidates).unwrap();
        // rbf:3 over Euclidean, reliability 0.8: the likelihoods (0.2, 1/2, 0.8) times 2 are
        // (0.4, 1, 1.6) on the uniform prior, total 3.
        belief.prefer(2, 0, 0.8).unwrap();
        let expected = [0.4 / 3.0, 1.0 / 3.0, 1.6 / 3.0];
        for (p, e) in belief.probabilities().iter().zip(expected) {
            assert!((p - e).abs() < 1e-15, "{p} vs {e}");
        }
        // Velocity over rbf:3, reliability 0.9: (0.4, 1.8, 0.32), total 2.52.
        belief.prefer(1, 2, 0.9).unwrap();
        let answers = [0.4, 1.8, 0.32];
        for (p, a) in belief.probabilities().iter().zip(answers) {
            assert!((p - a / 2.52).abs() < 1e-15, "{p} vs {}", a / 2.52);
        }
        assert_eq!(
            belief.log_evidence(),
            &[0.0; 3],
            "answers are not corrections"
        );
        // Two corrected points: the posterior is the corrections' evidence times the answers'.
        let xi = line(7, 1);
        let first = belief
            .interpret(&xi, &[Correction::new(2, vec![0.5])], Goal::Fixed)
            .unwrap();
        belief
            .interpret(&first, &[Correction::new(4, vec![0.3])], Goal::Fixed)
            .unwrap();
        let evidence = belief.log_evidence().to_vec();
        assert!(evidence[0] != evidence[1], "{evidence:?}");
        let top = evidence.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let unnormalised: Vec<f64> = evidence
            .iter()
            .zip(answers)
            .map(|(e, a)| (e - top).exp() * a)
            .collect();
        let total: f64 = unnormalised.iter().sum();
        for (p, u) in belief.probabilities().iter().zip(&unnormalised) {
            assert!((p - u / total).abs() < 1e-12, "{p} vs {}", u / total);
        }
    }

    #[test]
    fn bad_answers_are_refused_and_change_nothing() {
        let mut belief = Belief::new(vec![Norm::euclidean(), Norm::velocity()]).unwrap();
        belief.prefer(0, 1, 0.75).unwrap();
        let before = belief.clone();
        let message =
            |b: &mut Belief, c: usize, o: usize, r: f64| b.prefer(c, o, r).unwrap_err().to_string();
        let err = message(&mut belief, 2, 0, 0.9);
        assert!(
            err.contains("chosen (an index into the belief's 2 candidates) is 2"),
            "{err}"
        );
        let err = message(&mut belief, 0, 5, 0.9);
        assert!(
            err.contains("over (an index into the belief's 2 candidates) is 5"),
            "{err}"
        );
        let err = message(&mut belief, 1, 1, 0.9);
        assert!(
            err.contains("another candidate than the chosen one"),
            "{err}"
        );
        for r in [0.5, 1.0, 0.2, f64::NAN, f64::INFINITY] {
            let err = message(&mut belief, 0, 1, r);
            assert!(err.contains("reliability is"), "{err}");
            assert!(err.contains("(0.5, 1)"), "{err}");
        }
        assert_eq!(belief, before);
    }

    /// Equal to rounding: a reading sets its pinned points exactly, the extrapolation to within
    /// an ulp or two.
    fn close(got: &Trajectory, expected: &Trajectory) {
        for (g, e) in got.as_flat().iter().zip(expected.as_flat()) {
            assert!((g - e).abs() < 1e-15, "{g} vs {e}");
        }
    }

    /// Every candidate reads the plan through every point corrected so far, not the latest
    /// alone: its reading equals the extrapolation of the plan with all of them pinned, and
    /// the interpretation is the belief's mixture of those readings.
    #[test]
    fn readings_pass_through_every_corrected_point() {
        let candidates = vec![Norm::euclidean(), Norm::velocity()];
        let mut belief = Belief::new(candidates.clone()).unwrap();
        let xi = Trajectory::straight_line(&[0.0, 0.2], &[1.0, -0.4], 9).unwrap();
        let first = Correction::new(2, vec![0.6, 0.9]);
        let plan = belief
            .interpret(&xi, std::slice::from_ref(&first), Goal::Fixed)
            .unwrap();
        // The robot replans elsewhere; the person corrects waypoint 6, then 2 again.
        let replanned = Trajectory::straight_line(&[0.0, 0.2], &[1.0, -0.4], 9).unwrap();
        let second = Correction::new(6, vec![0.1, 0.5]);
        let mixed = belief
            .interpret(&replanned, std::slice::from_ref(&second), Goal::Fixed)
            .unwrap();
        let p = belief.probabilities();
        let both = [first.clone(), second.clone()];
        for (k, norm) in candidates.iter().enumerate() {
            let expected = extrapolate(&replanned, &both, norm, Goal::Fixed).unwrap();
            let got = belief
                .reading(k, &replanned, std::slice::from_ref(&second), Goal::Fixed)
                .unwrap();
            close(&got, &expected);
            assert_eq!(got.waypoint(2), first.q.as_slice(), "{norm}");
            assert_eq!(got.waypoint(6), second.q.as_slice(), "{norm}");
        }
        for t in 0..9 {
            for j in 0..2 {
                let expected: f64 = candidates
                    .iter()
                    .zip(&p)
                    .map(|(norm, p)| {
                        p * extrapolate(&replanned, &both, norm, Goal::Fixed)
                            .unwrap()
                            .waypoint(t)[j]
                    })
                    .sum();
                let got = mixed.waypoint(t)[j];
                assert!(
                    (got - expected).abs() < 1e-15,
                    "({t}, {j}): {got} vs {expected}"
                );
            }
        }
        // Waypoint 2 corrected again: its latest configuration replaces the first.
        let again = Correction::new(2, vec![0.3, 0.3]);
        belief
            .interpret(&plan, std::slice::from_ref(&again), Goal::Fixed)
            .unwrap();
        let got = belief
            .reading(1, &plan, std::slice::from_ref(&again), Goal::Fixed)
            .unwrap();
        let expected = extrapolate(
            &plan,
            &[second.clone(), again.clone()],
            &Norm::velocity(),
            Goal::Fixed,
        )
        .unwrap();
        close(&got, &expected);
        assert_eq!(got.waypoint(2), again.q.as_slice());
        let err = belief
            .reading(2, &plan, std::slice::from_ref(&again), Goal::Fixed)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("index into the belief's 2 candidates) is 2"),
            "{err}"
        );
    }

    /// A wide kernel that cannot pin nearby points together lets go of the oldest first and
    /// keeps the latest correction.
    #[test]
    fn a_wide_kernel_lets_go_of_the_oldest_points_it_cannot_pin() {
        let wide = Norm::rbf(5.0).unwrap();
        let mut belief = Belief::new(vec![wide.clone()]).unwrap();
        let xi = line(21, 1);
        let corrections = [
            Correction::new(2, vec![0.2]),
            Correction::new(10, vec![0.5]),
            Correction::new(11, vec![0.55]),
            Correction::new(12, vec![0.6]),
            Correction::new(13, vec![0.6]),
        ];
        for c in &corrections {
            belief
                .interpret(&xi, std::slice::from_ref(c), Goal::Fixed)
                .unwrap();
        }
        // The premise: all five together are refused as ill-conditioned, the last four are not.
        assert!(matches!(
            extrapolate(&xi, &corrections, &wide, Goal::Fixed),
            Err(Error::IllConditionedKernel { .. })
        ));
        let kept = extrapolate(&xi, &corrections[1..], &wide, Goal::Fixed).unwrap();
        let got = belief
            .reading(0, &xi, &corrections[4..], Goal::Fixed)
            .unwrap();
        close(&got, &kept);
        assert_eq!(got.waypoint(13), &[0.6]);
    }

    #[test]
    fn mixture_keeps_the_constraints_exact() {
        let mut belief = Belief::new(default_candidates()).unwrap();
        let xi = Trajectory::straight_line(&[0.1, -0.3, 0.7], &[1.1, 0.2, -0.4], 21).unwrap();
        let c = [Correction::new(7, vec![0.9, 0.8, 0.3])];
        let xibar = belief.interpret(&xi, &c, Goal::Fixed).unwrap();
        assert_eq!(xibar.waypoint(7), c[0].q.as_slice());
        assert_eq!(xibar.start(), xi.start());
        assert_eq!(xibar.goal(), xi.goal());
    }

    #[test]
    fn bad_inputs_are_refused_and_change_nothing() {
        assert!(
            Belief::new(vec![])
                .unwrap_err()
                .to_string()
                .contains("at least one candidate norm")
        );
        let err = Belief::new(vec![Norm::velocity(), Norm::euclidean(), Norm::velocity()])
            .unwrap_err()
            .to_string();
        assert!(err.contains("'velocity' is a candidate twice"), "{err}");
        assert!(err.contains("positions 0 and 2"), "{err}");

        let mut belief = Belief::new(vec![Norm::euclidean(), Norm::velocity()]).unwrap();
        let xi = line(5, 2);
        belief
            .interpret(&xi, &[Correction::new(2, vec![1.0, 1.0])], Goal::Fixed)
            .unwrap();
        let before = belief.clone();
        let err = belief
            .interpret(&xi, &[Correction::new(4, vec![1.0, 1.0])], Goal::Fixed)
            .unwrap_err()
            .to_string();
        assert!(err.contains("the goal is fixed"), "{err}");
        let err = belief
            .interpret(
                &line(6, 2),
                &[Correction::new(2, vec![1.0, 1.0])],
                Goal::Fixed,
            )
            .unwrap_err()
            .to_string();
        assert!(err.contains("6 waypoints x 2 joints"), "{err}");
        assert!(err.contains("5 waypoints x 2 joints"), "{err}");
        let err = belief
            .interpret(&xi, &[Correction::new(4, vec![1.0, 1.0])], Goal::Free)
            .unwrap_err()
            .to_string();
        assert!(err.contains("goal free"), "{err}");
        let err = belief
            .interpret(&xi, &[], Goal::Fixed)
            .unwrap_err()
            .to_string();
        assert!(err.contains("no corrections given"), "{err}");
        assert_eq!(belief, before);
    }

    /// rbf:2 and rbf:25% name one kernel at n = 9 (25% of the 8 intervals is 2): refused at the
    /// first reading, when n is known; at n = 13 they differ and are read.
    #[test]
    fn two_names_of_one_norm_are_refused_once_n_is_known() {
        let two_names =
            || Belief::new(vec!["rbf:2".parse().unwrap(), "rbf:25%".parse().unwrap()]).unwrap();
        let c = [Correction::new(4, vec![1.0])];
        let mut belief = two_names();
        let err = belief
            .interpret(&line(9, 1), &c, Goal::Fixed)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("'rbf:2' and 'rbf:25%' are the same norm at n = 9"),
            "{err}"
        );
        assert_eq!(belief, two_names(), "nothing was taken as evidence");
        two_names()
            .interpret(&line(13, 1), &c, Goal::Fixed)
            .unwrap();
    }
}
