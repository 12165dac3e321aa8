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
//! reading uses the same model the evidence scores, read back: its posterior mean given every
//! corrected point,
//!
//! ```text
//! xhat_k = m + sum_eta P(eta | r, k) K[:, S] (K[S, S] + eta s_K N)^{-1} (q_S - m_S)
//! ```
//!
//! S every waypoint corrected so far, s_K = mean(diag K[F, F]), N = 1 on the earlier points'
//! diagonal and 0 on the latest correction's (the robot meets the correction just given and
//! sees the earlier ones through the noise the evidence found), m the reference moved to the
//! current plan's ends. When the robot adopted the interpretation last returned, the reading
//! is xhat_k itself; when it replanned, the plan is extrapolated through xhat_k's values at the
//! earlier points and the latest correction, as the paper extrapolates one correction. Each
//! reading is held within the hull bound: per joint, no waypoint departs (from m, or from a
//! replanned plan) farther than the largest departure a correction asks of that joint, or
//! than the latest correction's own extrapolation makes; beyond it, it is cut.
//! The priors are never formed as n x n matrices (`prior.rs`).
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

use nalgebra::{DMatrix, DVector};

use crate::constraints::{Correction, Goal, check_corrections};
use crate::error::{Error, Result};
use crate::extrapolate::extrapolate;
use crate::norm::Norm;
use crate::prior::Prior;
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
    seen: Option<Box<Seen>>,
    /// The latest corrected configuration of every waypoint corrected so far.
    points: BTreeMap<usize, Vec<f64>>,
    /// The keys of `points`, oldest correction first (a waypoint corrected again moves last).
    order: Vec<usize>,
    /// log p(r | k), up to a constant shared by all candidates (0 before any evidence).
    log_evidence: Vec<f64>,
    /// The log likelihood of the person's answers ([`Belief::prefer`]) under each candidate,
    /// up to a shared constant (0 before any answer).
    log_answers: Vec<f64>,
    /// P(eta | corrections, k) over [`NOISE_RATIOS`] for every candidate: how noisy the
    /// corrections look under it, which its reading uses (uniform before any evidence).
    noise: Vec<[f64; NOISE_RATIOS.len()]>,
    /// The interpretation last returned: a plan equal to it is one the robot adopted.
    last: Option<Box<Trajectory>>,
    /// Whether the plan of the last [`Belief::interpret`] was the one adopted before it, for
    /// [`Belief::reading`] of that same plan.
    adopted_last: bool,
}

#[derive(Debug, Clone)]
struct Seen {
    reference: Trajectory,
    goal: Goal,
    /// Each candidate's prior covariance K at this length and goal rule.
    priors: Vec<Prior>,
}

/// The priors follow from the candidates, the length and the goal rule: equal when those are.
impl PartialEq for Seen {
    fn eq(&self, other: &Self) -> bool {
        self.reference == other.reference && self.goal == other.goal
    }
}

const UNIFORM_NOISE: [f64; NOISE_RATIOS.len()] =
    [1.0 / NOISE_RATIOS.len() as f64; NOISE_RATIOS.len()];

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
            noise: vec![UNIFORM_NOISE; k],
            last: None,
            adopted_last: false,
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
        posterior(&self.log_evidence, &self.log_answers)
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
    /// (given every point corrected so far: [`Belief::reading`]) and returns the belief's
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
        self.check_request(xi, corrections, goal)?;
        let seen = match &self.seen {
            Some(seen) => (**seen).clone(),
            None => {
                let priors = self
                    .candidates
                    .iter()
                    .map(|norm| Prior::new(norm, xi.len(), goal))
                    .collect::<Result<Vec<_>>>()?;
                // Names that differ can name one inner product at this length (a width given
                // in waypoints and one in percent, or two kernels too narrow to differ from
                // the identity): the evidence could never separate them.
                for (a, first) in priors.iter().enumerate() {
                    for (b, second) in priors.iter().enumerate().skip(a + 1) {
                        if first.same_as(second) {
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
                    priors,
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
        let mut seen = seen;
        let indices: Vec<usize> = points.keys().copied().collect();
        for prior in &mut seen.priors {
            prior.remember(&indices);
        }
        let (log_evidence, noise): (Vec<f64>, Vec<_>) = seen
            .priors
            .iter()
            .map(|prior| log_evidence(prior, &seen.reference, &points))
            .unzip();
        // Read before anything is kept: a reading refused leaves the belief as it was.
        let earlier = earlier_points(&order, &points, corrections);
        let mean = prior_mean(&seen.reference, xi, goal)?;
        let adopted = self.adopted(xi);
        let predictions = self
            .candidates
            .iter()
            .zip(&seen.priors)
            .zip(&noise)
            .map(|((norm, prior), noise)| {
                read_through(
                    norm,
                    Some((prior, noise)),
                    &mean,
                    xi,
                    adopted,
                    &earlier,
                    corrections,
                    goal,
                )
            })
            .collect::<Result<Vec<_>>>()?;

        let p = posterior(&log_evidence, &self.log_answers);
        if p.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "the belief's probabilities (a candidate's evidence could not be computed)"
                    .into(),
                value: p
                    .iter()
                    .copied()
                    .find(|v| !v.is_finite())
                    .unwrap_or(f64::NAN),
            });
        }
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
        self.seen = Some(Box::new(seen));
        self.points = points;
        self.order = order;
        self.log_evidence = log_evidence;
        self.noise = noise;
        self.adopted_last = adopted;
        self.last = Some(Box::new(mixed.clone()));
        Ok(mixed)
    }

    /// The checks every request passes before anything is read: the corrections, and the
    /// trajectory's shape and goal rule against those of the first.
    fn check_request(&self, xi: &Trajectory, corrections: &[Correction], goal: Goal) -> Result<()> {
        check_corrections(xi.len(), xi.dof(), corrections, goal)?;
        if let Some(seen) = &self.seen {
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
        }
        Ok(())
    }

    /// Candidate `k`'s reading of `xi` given `latest`, the corrections this belief has just
    /// taken as evidence (met exactly), and every earlier corrected point (seen through the
    /// noise the evidence found), as the module's documentation says. What
    /// [`Belief::interpret`] mixes, and what a person asked which reading they meant is shown.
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
        if latest.is_empty() {
            return Err(Error::NoCorrections);
        }
        self.check_request(xi, latest, goal)?;
        let earlier = earlier_points(&self.order, &self.points, latest);
        // The plan interpret was given was compared with the interpretation before it.
        let adopted = self.adopted_last;
        let Some(seen) = &self.seen else {
            return read_through(norm, None, xi, xi, false, &earlier, latest, goal);
        };
        let mean = prior_mean(&seen.reference, xi, goal)?;
        read_through(
            norm,
            Some((&seen.priors[k], &self.noise[k])),
            &mean,
            xi,
            adopted,
            &earlier,
            latest,
            goal,
        )
    }

    /// Whether `xi` is the interpretation last returned (to rounding): the robot adopted it
    /// rather than replanning.
    fn adopted(&self, xi: &Trajectory) -> bool {
        self.last.as_ref().is_some_and(|last| {
            let scale = 1.0 + last.as_flat().iter().fold(0.0f64, |m, v| m.max(v.abs()));
            xi.max_abs_diff(last) <= 1e-12 * scale
        })
    }

    /// P(eta | corrections, k) for every candidate over [`NOISE_RATIOS`]: how noisy the
    /// corrections look under each; its reading weighs its noise levels so.
    pub fn noise(&self) -> &[[f64; NOISE_RATIOS.len()]] {
        &self.noise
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

/// P(k) from the log evidence and the log likelihood of the answers (uniform prior).
fn posterior(log_evidence: &[f64], log_answers: &[f64]) -> Vec<f64> {
    let log_posterior: Vec<f64> = log_evidence
        .iter()
        .zip(log_answers)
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

/// The prior mean of the intended trajectory when the robot plans `xi`: the reference (the
/// deviation field is measured from it, whatever the robot planned since), moved to `xi`'s
/// start (and fixed goal) along a straight blend should those differ from the reference's, so
/// that a reading keeps the current plan's ends.
fn prior_mean(reference: &Trajectory, xi: &Trajectory, goal: Goal) -> Result<Trajectory> {
    let dof = xi.dof();
    let start: Vec<f64> = (0..dof)
        .map(|j| xi.start()[j] - reference.start()[j])
        .collect();
    let end: Vec<f64> = match goal {
        Goal::Fixed => (0..dof)
            .map(|j| xi.goal()[j] - reference.goal()[j])
            .collect(),
        Goal::Free => start.clone(),
    };
    if start.iter().chain(&end).all(|&d| d == 0.0) {
        return Ok(reference.clone());
    }
    let last = xi.last_index() as f64;
    let mut values = reference.as_flat().to_vec();
    for (t, row) in values.chunks_exact_mut(dof).enumerate() {
        let s = t as f64 / last;
        for ((v, a), b) in row.iter_mut().zip(&start).zip(&end) {
            *v += (1.0 - s) * a + s * b;
        }
    }
    let mut mean = Trajectory::from_flat(xi.len(), dof, values)?;
    mean.set_waypoint(0, xi.start())?;
    if goal == Goal::Fixed {
        mean.set_waypoint(xi.last_index(), xi.goal())?;
    }
    Ok(mean)
}

/// Candidate `norm`'s reading when the robot plans `xi` (see the module's documentation):
///
/// 1. the posterior mean under the prior centred on `mean` (the reference, [`prior_mean`])
///    given every corrected point, the `latest` exact and the `earlier` seen through the noise
///    the evidence found (eta weighted by P(eta | corrections, k));
/// 2. if the plan was `adopted` (it is the interpretation last returned), that mean itself;
///    otherwise `xi` extrapolated through its values at the earlier points and the latest
///    corrections, exactly, as the paper extrapolates (letting go of the oldest earlier points
///    while a kernel system is too ill-conditioned to pin them all);
/// 3. held within the hull bound ([`hull_bound`], centred on `mean` or on `xi`); a departure
///    beyond it is cut to it.
///
/// Without a prior yet (no evidence), the latest alone.
#[allow(clippy::too_many_arguments)]
fn read_through(
    norm: &Norm,
    prior: Option<(&Prior, &[f64; NOISE_RATIOS.len()])>,
    mean: &Trajectory,
    xi: &Trajectory,
    adopted: bool,
    earlier: &[Correction],
    latest: &[Correction],
    goal: Goal,
) -> Result<Trajectory> {
    let pin = |mut read: Trajectory, pinned: &[Correction]| -> Result<Trajectory> {
        for c in pinned.iter().chain(latest) {
            read.set_waypoint(c.index, &c.q)?;
        }
        Ok(read)
    };
    // The paper's extrapolation of the latest correction alone, from `from`. For a metric it
    // is the prior's posterior mean given it alone: from the column the belief already holds
    // (a kernel goes through the extrapolation, which refuses an ill-conditioned system).
    let metric = matches!(norm, Norm::FiniteDifference(_) | Norm::Euclidean(_));
    let alone_from = |from: &Trajectory| -> Result<Trajectory> {
        if let Some((prior, noise)) = prior
            && metric
            && let Some(read) = posterior_mean(prior, noise, from, &[], latest)?
        {
            return pin(read, &[]);
        }
        pin(extrapolate(from, latest, norm, goal)?, &[])
    };
    let alone = alone_from(xi)?;
    let Some((prior, noise)) = prior.filter(|_| !earlier.is_empty()) else {
        return Ok(alone);
    };
    let Some(estimate) = posterior_mean(prior, noise, mean, earlier, latest)? else {
        return Ok(alone);
    };
    if adopted {
        // The plan is the last interpretation, itself read from the reference: the reading
        // is the posterior mean itself, not a second extrapolation on top of the first
        // (which would read the other candidates' share of the mixture as this one's, and
        // re-interpolate an ill-conditioned kernel system through rounded points).
        let bound = hull_bound(mean, earlier.iter().chain(latest), &alone_from(mean)?);
        return pin(clip(estimate, mean, &bound)?, &[]);
    }
    let denoised: Vec<Correction> = earlier
        .iter()
        .map(|c| Correction::new(c.index, estimate.waypoint(c.index).to_vec()))
        .collect();
    let bound = hull_bound(xi, earlier.iter().chain(latest), &alone);
    for first in 0..denoised.len() {
        let mut pinned = denoised[first..].to_vec();
        pinned.extend_from_slice(latest);
        // A metric's K[S, S] is well conditioned (the extrapolation needs no let-go): read it
        // from the columns the belief holds rather than factor A[F, F] again.
        if metric && let Some(read) = posterior_mean(prior, noise, xi, &[], &pinned)? {
            return pin(clip(read, xi, &bound)?, &denoised[first..]);
        }
        match extrapolate(xi, &pinned, norm, goal) {
            Err(Error::IllConditionedKernel { .. }) => continue,
            read => return pin(clip(read?, xi, &bound)?, &denoised[first..]),
        }
    }
    Ok(alone)
}

/// Per joint, the largest departure from `mean` that `corrections` ask for, or that `alone`
/// (the latest corrections' own extrapolation) makes at any waypoint.
fn hull_bound<'a>(
    mean: &Trajectory,
    corrections: impl Iterator<Item = &'a Correction>,
    alone: &Trajectory,
) -> Vec<f64> {
    let mut bound = vec![0.0f64; mean.dof()];
    for c in corrections {
        for (b, (q, m)) in bound.iter_mut().zip(c.q.iter().zip(mean.waypoint(c.index))) {
            *b = b.max((q - m).abs());
        }
    }
    for t in 0..mean.len() {
        for (b, (a, m)) in bound
            .iter_mut()
            .zip(alone.waypoint(t).iter().zip(mean.waypoint(t)))
        {
            *b = b.max((a - m).abs());
        }
    }
    bound
}

/// `read` with every joint's departure from `mean` cut to within `bound`.
fn clip(read: Trajectory, mean: &Trajectory, bound: &[f64]) -> Result<Trajectory> {
    let dof = mean.dof();
    let mut values = read.as_flat().to_vec();
    for (row, m) in values
        .chunks_exact_mut(dof)
        .zip(mean.as_flat().chunks_exact(dof))
    {
        for ((v, m), b) in row.iter_mut().zip(m).zip(bound) {
            *v = m + (*v - m).clamp(-b, *b);
        }
    }
    Trajectory::from_flat(mean.len(), dof, values)
}

/// xi + sum_eta P(eta) K[:, S] (K[S, S] + eta scale N)^{-1} (q_S - xi_S), N = 1 on the
/// `noisy` points' diagonal and 0 on the `exact` ones'; None if that system cannot be solved.
fn posterior_mean(
    prior: &Prior,
    noise: &[f64; NOISE_RATIOS.len()],
    xi: &Trajectory,
    noisy: &[Correction],
    exact: &[Correction],
) -> Result<Option<Trajectory>> {
    let points: Vec<&Correction> = noisy.iter().chain(exact).collect();
    let indices: Vec<usize> = points.iter().map(|c| c.index).collect();
    let m = indices.len();
    let dof = xi.dof();
    let k_s = prior.columns(&indices);
    let k_ss = DMatrix::from_fn(m, m, |a, b| k_s[(indices[a], b)]);
    let change = DMatrix::from_fn(m, dof, |a, j| points[a].q[j] - xi.waypoint(indices[a])[j]);
    let mut weights = DMatrix::zeros(m, dof);
    for (&eta, &p) in NOISE_RATIOS.iter().zip(noise) {
        if p == 0.0 {
            continue;
        }
        let mut system = k_ss.clone();
        for a in 0..noisy.len() {
            system[(a, a)] += eta * prior.scale();
        }
        let Some(cholesky) = system.cholesky() else {
            return Ok(None);
        };
        weights += cholesky.solve(&change) * p;
    }
    let deviation = k_s * weights;
    let mut values = xi.as_flat().to_vec();
    for (t, row) in values.chunks_exact_mut(dof).enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v += deviation[(t, j)];
        }
    }
    if !values.iter().all(|v| v.is_finite()) {
        return Ok(None);
    }
    Trajectory::from_flat(xi.len(), dof, values).map(Some)
}

/// log p(r | k) up to a constant shared by all candidates, for the deviations of `points` from
/// `reference` under the prior `prior` (see the module's documentation), and P(eta | r, k) over
/// [`NOISE_RATIOS`]; 0 and uniform with fewer than two corrected waypoints, or no deviation at
/// all, where no candidate is favoured.
fn log_evidence(
    prior: &Prior,
    reference: &Trajectory,
    points: &BTreeMap<usize, Vec<f64>>,
) -> (f64, [f64; NOISE_RATIOS.len()]) {
    let indices: Vec<usize> = points.keys().copied().collect();
    let m = indices.len();
    let dof = reference.dof();
    let deviations: Vec<DVector<f64>> = (0..dof)
        .map(|j| {
            DVector::from_fn(m, |a, _| {
                points[&indices[a]][j] - reference.waypoint(indices[a])[j]
            })
        })
        .collect();
    let deviated = deviations.iter().any(|r| r.iter().any(|&v| v != 0.0));
    if m < 2 || !deviated {
        return (0.0, UNIFORM_NOISE);
    }
    let scale = prior.scale();
    let k = prior.columns(&indices);
    let scored = (dof * m) as f64;
    let per_ratio: Vec<f64> = NOISE_RATIOS
        .iter()
        .map(|&eta| {
            let k_s = DMatrix::from_fn(m, m, |a, b| {
                k[(indices[a], b)] / scale + if a == b { eta } else { 0.0 }
            });
            let Some(cholesky) = k_s.cholesky() else {
                return f64::NEG_INFINITY;
            };
            let log_det: f64 = 2.0 * cholesky.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
            let quadratic: f64 = deviations.iter().map(|r| r.dot(&cholesky.solve(r))).sum();
            -(dof as f64) / 2.0 * log_det - scored / 2.0 * quadratic.ln()
        })
        .collect();
    let top = per_ratio.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let relative: Vec<f64> = per_ratio.iter().map(|l| (l - top).exp()).collect();
    let total: f64 = relative.iter().sum();
    let mut noise = [0.0; NOISE_RATIOS.len()];
    for (n, r) in noise.iter_mut().zip(&relative) {
        *n = r / total;
    }
    (top + (total / per_ratio.len() as f64).ln(), noise)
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

    /// K of `norm` at length `n` with a fixed goal, by dense inversion (independent of the
    /// banded and kernel forms the belief uses).
    fn dense_k(norm: &Norm, n: usize) -> DMatrix<f64> {
        crate::prior::dense_k(norm, n, Goal::Fixed)
    }

    /// Every candidate's reading is its posterior mean with the earlier corrections seen
    /// through the noise its evidence found and the latest met exactly: checked against a
    /// dense Gaussian-process computation written here, noise weights included.
    #[test]
    fn readings_are_the_posterior_mean_with_earlier_points_noisy() {
        let candidates = vec![Norm::euclidean(), Norm::velocity(), Norm::rbf(2.0).unwrap()];
        let mut belief = Belief::new(candidates.clone()).unwrap();
        let n = 11;
        let xi = Trajectory::straight_line(&[0.0, 0.2], &[1.0, -0.4], n).unwrap();
        // Deviations of one sign and shape (0.3-0.4, 0.4-0.55 rad); rbf:2 overshoots the
        // largest of them between 5 and 7 and is cut there.
        let given = [
            Correction::new(3, vec![0.6, 0.42]),
            Correction::new(7, vec![1.05, 0.28]),
            Correction::new(5, vec![0.9, 0.45]),
        ];
        let mut plan = xi.clone();
        for c in &given[..2] {
            plan = belief
                .interpret(&plan, std::slice::from_ref(c), Goal::Fixed)
                .unwrap();
        }
        // The robot replans elsewhere; the person corrects waypoint 5.
        let replanned = Trajectory::straight_line(&[0.0, 0.2], &[1.0, -0.4], n).unwrap();
        let mixed = belief
            .interpret(&replanned, &given[2..], Goal::Fixed)
            .unwrap();
        let p = belief.probabilities();
        let mut expected_mixture = DMatrix::<f64>::zeros(n, 2);
        for (k, norm) in candidates.iter().enumerate() {
            let kk = dense_k(norm, n);
            let scale = (1..n - 1).map(|i| kk[(i, i)]).sum::<f64>() / (n - 2) as f64;
            let s = [3usize, 7, 5];
            // P(eta | r, k) from the deviations from the first trajectory, every point noisy.
            let per_eta: Vec<f64> = NOISE_RATIOS
                .iter()
                .map(|eta| {
                    let k_s = DMatrix::from_fn(3, 3, |a, b| {
                        kk[(s[a], s[b])] / scale + if a == b { *eta } else { 0.0 }
                    });
                    let inv = k_s.clone().try_inverse().unwrap();
                    let q: f64 = (0..2)
                        .map(|j| {
                            let r =
                                DVector::from_fn(3, |a, _| given[a].q[j] - xi.waypoint(s[a])[j]);
                            r.dot(&(&inv * &r))
                        })
                        .sum();
                    (-(k_s.determinant().ln()) - 3.0 * q.ln()).exp()
                })
                .collect();
            let total: f64 = per_eta.iter().sum();
            for (got, e) in belief.noise()[k].iter().zip(&per_eta) {
                assert!(
                    (got - e / total).abs() < 1e-12,
                    "{norm}: {got} vs {}",
                    e / total
                );
            }
            // The reading of the replanned trajectory: 3 and 7 noisy, 5 exact.
            let mut expected = DMatrix::<f64>::zeros(n, 2);
            for (eta, w) in NOISE_RATIOS.iter().zip(&per_eta) {
                let mut system = DMatrix::from_fn(3, 3, |a, b| kk[(s[a], s[b])]);
                system[(0, 0)] += eta * scale;
                system[(1, 1)] += eta * scale;
                let y = DMatrix::from_fn(3, 2, |a, j| given[a].q[j] - replanned.waypoint(s[a])[j]);
                let k_ts = DMatrix::from_fn(n, 3, |t, a| kk[(t, s[a])]);
                expected += k_ts * system.try_inverse().unwrap() * y * (w / total);
            }
            // Held within the hull: per joint, the largest change a correction asks, or the
            // latest correction's own extrapolation makes.
            let alone = extrapolate(&replanned, &given[2..], norm, Goal::Fixed).unwrap();
            let hull: Vec<f64> = (0..2)
                .map(|j| {
                    let asked = given
                        .iter()
                        .map(|c| (c.q[j] - replanned.waypoint(c.index)[j]).abs());
                    let made =
                        (0..n).map(|t| (alone.waypoint(t)[j] - replanned.waypoint(t)[j]).abs());
                    asked.chain(made).fold(0.0, f64::max)
                })
                .collect();
            let got = belief
                .reading(k, &replanned, &given[2..], Goal::Fixed)
                .unwrap();
            for t in 0..n {
                for j in 0..2 {
                    let e = replanned.waypoint(t)[j] + expected[(t, j)].clamp(-hull[j], hull[j]);
                    let g = got.waypoint(t)[j];
                    assert!((g - e).abs() < 1e-12, "{norm} ({t}, {j}): {g} vs {e}");
                    expected_mixture[(t, j)] += p[k] * e;
                }
            }
            assert_eq!(
                got.waypoint(5),
                given[2].q.as_slice(),
                "{norm}: latest exact"
            );
            assert_ne!(
                got.waypoint(3),
                given[0].q.as_slice(),
                "{norm}: earlier noisy"
            );
        }
        for t in 0..n {
            for j in 0..2 {
                let (g, e) = (mixed.waypoint(t)[j], expected_mixture[(t, j)]);
                assert!((g - e).abs() < 1e-12, "mixture ({t}, {j}): {g} vs {e}");
            }
        }
        let err = belief
            .reading(3, &plan, &given[2..], Goal::Fixed)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("index into the belief's 3 candidates) is 3"),
            "{err}"
        );
    }

    /// A robot that adopts each interpretation: every candidate's reading is then exactly its
    /// posterior mean centred on the reference (the first trajectory), the earlier points noisy
    /// and the latest exact, and the interpretation the belief's mixture of those; computed
    /// here densely, noise weights included, for two candidates over three corrections.
    #[test]
    fn an_adopted_plan_is_read_as_each_candidates_own_posterior() {
        let candidates = vec![Norm::euclidean(), Norm::rbf(2.0).unwrap()];
        let mut belief = Belief::new(candidates.clone()).unwrap();
        let n = 11;
        let reference = Trajectory::straight_line(&[0.0], &[1.0], n).unwrap();
        let given = [(3, 0.55), (6, 0.95), (4, 0.7)];
        let mut plan = reference.clone();
        for (t, q) in given {
            plan = belief
                .interpret(&plan, &[Correction::new(t, vec![q])], Goal::Fixed)
                .unwrap();
        }
        let s = [3usize, 6, 4];
        let y: Vec<f64> = given
            .iter()
            .map(|(t, q)| q - reference.waypoint(*t)[0])
            .collect();
        let p = belief.probabilities();
        for t in 0..n {
            let mut expected = reference.waypoint(t)[0];
            for (k, norm) in candidates.iter().enumerate() {
                let kk = dense_k(norm, n);
                let scale = (1..n - 1).map(|i| kk[(i, i)]).sum::<f64>() / (n - 2) as f64;
                let r = DVector::from_vec(y.clone());
                let weights: Vec<f64> = NOISE_RATIOS
                    .iter()
                    .map(|eta| {
                        let k_s = DMatrix::from_fn(3, 3, |a, b| {
                            kk[(s[a], s[b])] / scale + if a == b { *eta } else { 0.0 }
                        });
                        let q = r.dot(&(k_s.clone().try_inverse().unwrap() * &r));
                        (-(k_s.determinant().ln()) / 2.0 - 1.5 * q.ln()).exp()
                    })
                    .collect();
                let total: f64 = weights.iter().sum();
                let mut deviation = 0.0;
                for (eta, w) in NOISE_RATIOS.iter().zip(&weights) {
                    let mut system = DMatrix::from_fn(3, 3, |a, b| kk[(s[a], s[b])]);
                    system[(0, 0)] += eta * scale;
                    system[(1, 1)] += eta * scale;
                    let alpha = system.try_inverse().unwrap() * &r;
                    deviation += w / total * (0..3).map(|a| kk[(t, s[a])] * alpha[a]).sum::<f64>();
                }
                expected += p[k] * deviation;
            }
            let got = plan.waypoint(t)[0];
            assert!(
                (got - expected).abs() < 1e-12,
                "waypoint {t}: {got} vs {expected}"
            );
        }
        assert_eq!(plan.waypoint(4), &[0.7], "the latest exact");
    }

    /// What `reading` gives is what `interpret` mixed, for an adopted plan, under both goal
    /// rules (a review found `reading` comparing the plan with the wrong interpretation).
    #[test]
    fn readings_are_what_interpret_mixed() {
        for goal in [Goal::Fixed, Goal::Free] {
            let mut belief = Belief::new(default_candidates()).unwrap();
            let zeros = line(21, 1);
            let m1 = belief
                .interpret(&zeros, &[Correction::new(5, vec![0.5])], goal)
                .unwrap();
            let m2 = belief
                .interpret(&m1, &[Correction::new(12, vec![0.3])], goal)
                .unwrap();
            let last = if goal == Goal::Free { 20 } else { 16 };
            let latest = [Correction::new(last, vec![-0.2])];
            let m3 = belief.interpret(&m2, &latest, goal).unwrap();
            let p = belief.probabilities();
            for t in 0..21 {
                let mixed: f64 = (0..p.len())
                    .map(|k| p[k] * belief.reading(k, &m2, &latest, goal).unwrap().waypoint(t)[0])
                    .sum();
                let got = m3.waypoint(t)[0];
                assert!(
                    (mixed - got).abs() < 1e-12,
                    "{goal:?} at {t}: {mixed} vs {got}"
                );
            }
        }
    }

    /// `reading` checks what it is given as `interpret` does: an error, never a panic.
    #[test]
    fn reading_refuses_bad_requests() {
        let mut belief = Belief::new(vec![Norm::euclidean(), Norm::velocity()]).unwrap();
        let xi = line(9, 1);
        belief
            .interpret(&xi, &[Correction::new(3, vec![0.5])], Goal::Fixed)
            .unwrap();
        for (plan, c, goal) in [
            (line(9, 1), Correction::new(0, vec![0.1]), Goal::Fixed),
            (line(9, 1), Correction::new(8, vec![0.1]), Goal::Fixed),
            (line(9, 1), Correction::new(20, vec![0.1]), Goal::Fixed),
            (line(12, 1), Correction::new(4, vec![0.1]), Goal::Fixed),
            (line(9, 1), Correction::new(4, vec![0.1]), Goal::Free),
            (line(9, 1), Correction::new(4, vec![0.1, 0.2]), Goal::Fixed),
        ] {
            for k in 0..2 {
                assert!(
                    belief
                        .reading(k, &plan, std::slice::from_ref(&c), goal)
                        .is_err()
                );
            }
        }
        assert!(belief.reading(0, &xi, &[], Goal::Fixed).is_err());
    }

    /// Norms that are one prior at this length under two names are refused, however they are
    /// written: kernels too narrow to differ from the identity, and two such kernels.
    #[test]
    fn equal_priors_under_two_names_are_refused() {
        for (a, b) in [
            ("euclidean", "rbf:0.01"),
            ("rbf:0.05", "rbf:0.06"),
            ("rbf:2", "rbf:25%"),
        ] {
            let mut belief = Belief::new(vec![a.parse().unwrap(), b.parse().unwrap()]).unwrap();
            let err = belief
                .interpret(&line(9, 1), &[Correction::new(4, vec![1.0])], Goal::Fixed)
                .unwrap_err()
                .to_string();
            assert!(
                err.contains(&format!("'{a}' and '{b}' are the same norm")),
                "{err}"
            );
        }
        let mut belief =
            Belief::new(vec!["rbf:1".parse().unwrap(), "rbf:1.5".parse().unwrap()]).unwrap();
        belief
            .interpret(&line(9, 1), &[Correction::new(4, vec![1.0])], Goal::Fixed)
            .unwrap();
    }

    /// A kernel too wide for the trajectory (its variance given the ends lost to rounding) is
    /// refused, as the extrapolation refuses it, rather than read from rounding.
    #[test]
    fn a_kernel_too_wide_for_the_trajectory_is_refused() {
        for sigma in ["rbf:1e5", "rbf:1e8"] {
            let mut belief = Belief::new(vec![Norm::euclidean(), sigma.parse().unwrap()]).unwrap();
            let before = belief.clone();
            let err = belief
                .interpret(&line(21, 1), &[Correction::new(5, vec![0.5])], Goal::Fixed)
                .unwrap_err()
                .to_string();
            assert!(err.contains("too wide for 21 waypoints"), "{sigma}: {err}");
            assert!(err.contains("rbf:1000"), "{sigma}: {err}");
            assert_eq!(belief, before);
        }
    }

    /// Issue 31's repro: a zero trajectory, earlier corrections 13 -> 0.5, 15 -> 0.3,
    /// 18 -> 0.8, the latest 19 -> -0.2. Every reading, and so the mixture, stays within the
    /// hull bound: no waypoint moves farther than the largest change a correction asks (0.8),
    /// or than the latest correction's own extrapolation moves it. Before the noisy readings
    /// and the bound, the mixture reached 2.51 rad at waypoint 7, which nobody corrected, and
    /// rbf:5's reading 35.4.
    #[test]
    fn readings_stay_within_what_the_corrections_justify() {
        let mut belief = Belief::new(default_candidates()).unwrap();
        let xi = line(21, 1);
        for (t, q) in [(13, 0.5), (15, 0.3), (18, 0.8)] {
            belief
                .interpret(&xi, &[Correction::new(t, vec![q])], Goal::Fixed)
                .unwrap();
        }
        let latest = [Correction::new(19, vec![-0.2])];
        let mixed = belief.interpret(&xi, &latest, Goal::Fixed).unwrap();
        let mut widest = 0.0f64;
        for (k, norm) in default_candidates().iter().enumerate() {
            let alone = extrapolate(&xi, &latest, norm, Goal::Fixed).unwrap();
            let hull = alone.waypoints().map(|q| q[0].abs()).fold(0.8f64, f64::max);
            widest = widest.max(hull);
            let read = belief.reading(k, &xi, &latest, Goal::Fixed).unwrap();
            for t in 0..21 {
                let v = read.waypoint(t)[0];
                assert!(v.abs() <= hull, "{norm} at {t}: {v} (bound {hull})");
            }
            assert_eq!(read.waypoint(19), &[-0.2]);
        }
        assert!(
            widest < 0.81,
            "the latest's own extrapolation stays small: {widest}"
        );
        for t in 0..21 {
            let v = mixed.waypoint(t)[0];
            assert!(v.abs() <= widest * (1.0 + 1e-12), "mixture at {t}: {v}");
        }
        assert!(mixed.waypoint(7)[0].abs() < 0.5, "{}", mixed.waypoint(7)[0]);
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
