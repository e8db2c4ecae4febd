//! A session: one robot–human pair's configuration and belief, and the `step` rule
//! for applying observations (`docs/model.md` §4, §6). No HTTP, no storage.

use std::cell::RefCell;
use std::sync::Arc;

use super::belief::{jsd, Belief, BeliefError};
use super::dynamics::State;
use super::evidence::{Evidence, EvidenceCounting, Fit, FitSettings};
use super::grid::Grid;
use super::human::{HumanModel, HumanParams, ResponseContext};
use super::hypothesis::HypothesisSpace;
use super::idm::IdmParams;
use super::likelihood::LikelihoodScratch;
use super::predictive::{is_out_of_grid, probability_integral_transform};
use super::speed_band::SpeedBand;

/// A validated session configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionConfig {
    /// Step length, s.
    pub dt: f64,
    /// The hypothesis set Φ: the estimated parameters, their grids and the model
    /// families.
    pub space: HypothesisSpace,
    /// The human model: its families, the fields that are not estimated, β and U^H.
    pub human: HumanModel,
    /// U^R, m/s².
    pub robot_actions: Grid,
    /// Where plans may take the robot (`docs/model.md` §5.4), unless a plan request sets
    /// its own.
    pub robot_speed: SpeedBand,
    /// IDM parameters of every background vehicle.
    pub background: IdmParams,
    /// The initial belief, normalised.
    pub prior: Belief,
    /// ε ∈ [0, 1).
    pub mixing: f64,
    /// How an observation's evidence is counted (`docs/model.md` §4.6).
    pub evidence: EvidenceCounting,
    /// The credible level of the estimate's intervals, in (0, 1) (`docs/model.md` §4.4).
    pub level: f64,
    /// The model-fit test's window and alarm threshold (`docs/model.md` §4.5).
    pub fit: FitSettings,
}

impl SessionConfig {
    /// The default step length, s.
    pub const DEFAULT_DT: f64 = 0.1;
    /// The default robot action grid U^R: −3…2 m/s² in 9 steps of 0.625.
    pub const DEFAULT_ROBOT_ACTIONS: Grid = Grid::constant(-3.0, 2.0, 9);
    /// The default mixing rate ε: 0, the paper's exact recursion.
    pub const DEFAULT_MIXING: f64 = 0.0;

    /// The human parameters of every hypothesis, in Φ's order.
    pub fn hypotheses(&self) -> Vec<HumanParams> {
        self.space.all_params(&self.human.params)
    }

    /// `log p(u_H | s, u_R, φ)` for every φ into `out` (`docs/model.md` §3.3).
    ///
    /// Uses a per-thread [`LikelihoodScratch`], so that it allocates nothing but
    /// `out`'s growth; [`SessionConfig::log_likelihoods_with`] takes an explicit one.
    pub fn log_likelihoods(
        &self,
        hypotheses: &[HumanParams],
        state: &State,
        robot_action: f64,
        human_action: f64,
        out: &mut Vec<f64>,
    ) {
        let ctx = self.context(state, robot_action);
        self.log_likelihoods_in(&ctx, hypotheses, human_action, out);
    }

    /// What the human's utility needs of `(s, u_R)` in this session (its background
    /// IDM and dt).
    pub fn context(&self, state: &State, robot_action: f64) -> ResponseContext {
        ResponseContext::new(state, robot_action, &self.background, self.dt)
    }

    /// [`SessionConfig::log_likelihoods`] in a context already built, with the
    /// per-thread scratch.
    fn log_likelihoods_in(
        &self,
        ctx: &ResponseContext,
        hypotheses: &[HumanParams],
        human_action: f64,
        out: &mut Vec<f64>,
    ) {
        thread_local! {
            static SCRATCH: RefCell<LikelihoodScratch> = RefCell::default();
        }
        SCRATCH.with_borrow_mut(|scratch| {
            self.human
                .log_likelihoods_into(ctx, hypotheses, human_action, scratch, out)
        });
    }

    /// [`SessionConfig::log_likelihoods`] reusing `scratch`: no allocation once the
    /// buffers have grown to |U^H| and `out` to |Φ|. The values are
    /// [`HumanModel::log_likelihoods_into`]'s (within a few ulp of
    /// [`HumanModel::log_likelihood`]'s).
    pub fn log_likelihoods_with(
        &self,
        hypotheses: &[HumanParams],
        state: &State,
        robot_action: f64,
        human_action: f64,
        scratch: &mut LikelihoodScratch,
        out: &mut Vec<f64>,
    ) {
        let ctx = self.context(state, robot_action);
        self.human
            .log_likelihoods_into(&ctx, hypotheses, human_action, scratch, out);
    }
}

/// One observation (s, u_R, u_H) with the client's step counter.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// The client's step counter: it must increase from one applied observation to
    /// the next ([`Session::observe`]).
    pub step: u64,
    /// The state s both vehicles acted in.
    pub state: State,
    /// u_R, the robot's action in `state`, m/s².
    pub robot_action: f64,
    /// u_H, the human's action in `state`, m/s²; any real number, not only a point
    /// of U^H.
    pub human_action: f64,
}

impl Observation {
    /// A stable 64-bit FNV-1a digest of every number of the observation, so that a
    /// retry can be told from a conflicting body across processes and restarts.
    pub fn fingerprint(&self) -> u64 {
        let mut h = Fnv1a::default();
        self.feed(&mut h);
        h.0
    }

    fn feed(&self, h: &mut Fnv1a) {
        h.write(self.step);
        h.write(self.robot_action.to_bits());
        h.write(self.human_action.to_bits());
        for v in self.state.vehicles() {
            h.write(v.role as u64);
            h.write(v.lane as u64);
            h.write(v.x.to_bits());
            h.write(v.v.to_bits());
            h.write(v.length.to_bits());
        }
    }
}

struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    fn write(&mut self, word: u64) {
        for byte in word.to_le_bytes() {
            self.0 ^= u64::from(byte);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// What the last applied request was, kept so that a retry is answered without
/// applying it twice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LastApplied {
    /// The step of the request's last observation.
    pub step: u64,
    /// Digest of the request's observations, in order.
    pub fingerprint: u64,
    /// JSD(belief before, belief after) of the request's last observation, nats.
    pub jsd_step: f64,
}

/// The answer to an observation request.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationOutcome {
    /// The step of the last observation of the request.
    pub step: u64,
    /// JSD(belief before, belief after) of the last observation, nats.
    pub jsd_step: f64,
    /// How many observations this request applied (0 for a replayed retry).
    pub applied: usize,
    /// The positions in the batch of the observations whose human action lies
    /// outside the human action grid's cells: accepted, and reported.
    pub out_of_grid: Vec<usize>,
}

/// Why a batch of observations was refused; the session is left unchanged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SessionError {
    /// The batch starts before the last applied step.
    #[error("step {step} is not after the last applied step {last}")]
    StaleStep {
        /// The batch's first step.
        step: u64,
        /// The last applied step.
        last: u64,
    },
    /// The batch starts at the last applied step but is not that request re-sent.
    #[error("step {step} was already applied with a different body")]
    ConflictingRetry {
        /// The batch's first step, the last applied one.
        step: u64,
    },
    /// Within the batch, a step does not exceed the one before it.
    #[error("observation {index}: steps in a batch must increase ({step} follows {previous})")]
    BatchNotIncreasing {
        /// The offending observation's position in the batch.
        index: usize,
        /// Its step.
        step: u64,
        /// The step of the observation before it.
        previous: u64,
    },
    /// The belief could not be updated with an observation of the batch.
    #[error("observation {index}: {source}")]
    Belief {
        /// The observation's position in the batch.
        index: usize,
        /// Why the update was refused.
        #[source]
        source: BeliefError,
    },
}

/// One robot–human pair: configuration, belief and the step counter.
#[derive(Debug, Clone, PartialEq)]
pub struct Session {
    config: Arc<SessionConfig>,
    hypotheses: Arc<[HumanParams]>,
    belief: Belief,
    observations: u64,
    last: Option<LastApplied>,
    evidence: Evidence,
}

impl Session {
    /// A new session of `config`: its prior as the belief, no observation applied.
    pub fn new(config: Arc<SessionConfig>) -> Self {
        let belief = config.prior.clone();
        Self::restore(config, belief, 0, None)
    }

    /// A session from stored parts; `belief` must have |Φ| entries.
    pub fn restore(
        config: Arc<SessionConfig>,
        belief: Belief,
        observations: u64,
        last: Option<LastApplied>,
    ) -> Self {
        let hypotheses = config.hypotheses().into();
        Self::restore_shared(config, hypotheses, belief, observations, last)
    }

    /// A new session of `config` whose hypothesis table is `hypotheses`, shared with
    /// other sessions of the same configuration: |Φ| [`HumanParams`] (2.4 KiB at
    /// |Φ| 30) not built again per session. `hypotheses` must be
    /// `config.hypotheses()`.
    pub fn new_shared(config: Arc<SessionConfig>, hypotheses: Arc<[HumanParams]>) -> Self {
        let belief = config.prior.clone();
        Self::restore_shared(config, hypotheses, belief, 0, None)
    }

    /// [`Session::restore`] with the hypothesis table `hypotheses`, which must be
    /// `config.hypotheses()`.
    pub fn restore_shared(
        config: Arc<SessionConfig>,
        hypotheses: Arc<[HumanParams]>,
        belief: Belief,
        observations: u64,
        last: Option<LastApplied>,
    ) -> Self {
        debug_assert_eq!(belief.len(), config.space.len());
        debug_assert_eq!(hypotheses.len(), config.space.len());
        Self {
            config,
            hypotheses,
            belief,
            observations,
            last,
            evidence: Evidence::default(),
        }
    }

    /// This session with the stored residual state `evidence` (the window cut to the
    /// configured length).
    pub fn with_evidence(mut self, mut evidence: Evidence) -> Self {
        while evidence.window.len() > self.config.fit.window {
            evidence.window.pop_front();
        }
        self.evidence = evidence;
        self
    }

    /// The residual state: what the evidence weight and the fit test are computed from.
    pub fn evidence(&self) -> &Evidence {
        &self.evidence
    }

    /// η, the weight the next observation's evidence gets (`docs/model.md` §4.6); the
    /// planner's rollouts count their hypothetical observations with it too.
    pub fn evidence_weight(&self) -> f64 {
        self.evidence.weight(self.config.evidence)
    }

    /// The model-fit test over the recent residuals (`docs/model.md` §4.5).
    pub fn fit(&self) -> Fit {
        self.evidence.fit(&self.config.fit)
    }

    /// The session's configuration.
    pub fn config(&self) -> &Arc<SessionConfig> {
        &self.config
    }

    /// The human parameters of every hypothesis, in Φ's order.
    pub fn hypotheses(&self) -> &[HumanParams] {
        &self.hypotheses
    }

    /// [`Session::hypotheses`], as the shared table.
    pub fn shared_hypotheses(&self) -> &Arc<[HumanParams]> {
        &self.hypotheses
    }

    /// The current belief over Φ.
    pub fn belief(&self) -> &Belief {
        &self.belief
    }

    /// How many observations have been applied.
    pub fn observations(&self) -> u64 {
        self.observations
    }

    /// The last applied request (`None` before the first), kept to answer its retry.
    pub fn last_applied(&self) -> Option<LastApplied> {
        self.last
    }

    /// Applies `batch` in order, all or nothing (`docs/model.md` §4, and §6's `step` rule):
    /// - steps must increase strictly, within the batch and after the last applied one;
    /// - a request equal to the last applied one (same last step, same observations)
    ///   is a retry: it returns the stored answer and applies nothing;
    /// - the same step with another body, or an older step, is an error.
    ///
    /// On any error the session is unchanged. `batch` must not be empty.
    pub fn observe(&mut self, batch: &[Observation]) -> Result<ObservationOutcome, SessionError> {
        self.observe_tagged(batch, None)
    }

    /// [`Session::observe`], with `tag`, a digest of what the request holds beyond
    /// the numbers an [`Observation`] keeps (the server's: the vehicles' ids), made
    /// part of the retry fingerprint: the last request re-sent with other ids is a
    /// conflict, not a retry.
    pub fn observe_tagged(
        &mut self,
        batch: &[Observation],
        tag: Option<u64>,
    ) -> Result<ObservationOutcome, SessionError> {
        debug_assert!(!batch.is_empty());
        let first = &batch[0];
        let last_step = batch[batch.len() - 1].step;
        let mut digest = Fnv1a::default();
        for o in batch {
            o.feed(&mut digest);
        }
        if let Some(tag) = tag {
            digest.write(tag);
        }
        if let Some(last) = self.last {
            if last_step == last.step && digest.0 == last.fingerprint {
                return Ok(ObservationOutcome {
                    step: last.step,
                    jsd_step: last.jsd_step,
                    applied: 0,
                    out_of_grid: Vec::new(),
                });
            }
            if first.step == last.step {
                return Err(SessionError::ConflictingRetry { step: first.step });
            }
            if first.step < last.step {
                return Err(SessionError::StaleStep {
                    step: first.step,
                    last: last.step,
                });
            }
        }
        for (index, pair) in batch.windows(2).enumerate() {
            if pair[1].step <= pair[0].step {
                return Err(SessionError::BatchNotIncreasing {
                    index: index + 1,
                    step: pair[1].step,
                    previous: pair[0].step,
                });
            }
        }

        // All or nothing: the batch is applied to a copy. `jsd_step` is the last
        // observation's, so only the belief before that one is kept: for a single
        // observation it is the session's own, and nothing is copied a second time.
        let mut belief = self.belief.clone();
        let mut evidence = self.evidence.clone();
        let mut before_last: Option<Belief> = None;
        let mut log_lik = Vec::with_capacity(belief.len());
        let mut out_of_grid = Vec::new();
        let human = &self.config.human;
        for (index, o) in batch.iter().enumerate() {
            // The residual under the predictive before this observation (§4.5).
            let ctx = self.config.context(&o.state, o.robot_action);
            let pit = probability_integral_transform(
                human,
                &ctx,
                &self.hypotheses,
                belief.probs(),
                o.human_action,
            );
            if is_out_of_grid(human, o.human_action) {
                evidence.out_of_grid += 1;
                out_of_grid.push(index);
            }
            let weight = evidence.weight(self.config.evidence);
            self.config
                .log_likelihoods_in(&ctx, &self.hypotheses, o.human_action, &mut log_lik);
            if index + 1 == batch.len() && index > 0 {
                before_last = Some(belief.clone());
            }
            belief
                .update_weighted(&log_lik, weight, self.config.mixing)
                .map_err(|source| SessionError::Belief { index, source })?;
            evidence.record(Evidence::normal_score(pit), self.config.fit.window);
        }
        let before = before_last.as_ref().unwrap_or(&self.belief);
        let jsd_step = jsd(before.probs(), belief.probs());

        self.belief = belief;
        self.evidence = evidence;
        self.observations += batch.len() as u64;
        self.last = Some(LastApplied {
            step: last_step,
            fingerprint: digest.0,
            jsd_step,
        });
        Ok(ObservationOutcome {
            step: last_step,
            jsd_step,
            applied: batch.len(),
            out_of_grid,
        })
    }
}
