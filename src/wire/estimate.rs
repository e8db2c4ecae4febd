//! What a belief says about the human, as every answer and event carries it: point
//! estimates, credible intervals, the model-fit test and the evidence weight
//! (`docs/model.md` §4.3–4.6).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::model::{interval, Session};

/// Estimates of the estimated parameters, keyed by name, with their credible
/// intervals, and how well the model explains the recent observations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Estimate {
    /// The grid values of the most likely hypothesis (ties: lowest index).
    #[schema(value_type = Object, example = json!({"desired_velocity": 23.59}))]
    pub map: BTreeMap<String, f64>,
    /// The belief-weighted mean of each parameter (over all of Φ).
    #[schema(value_type = Object, example = json!({"desired_velocity": 23.1}))]
    pub mean: BTreeMap<String, f64>,
    /// The belief's total mass on each listed model family: its posterior.
    #[schema(value_type = Object, example = json!({"features": 0.04, "idm": 0.96}))]
    pub models: BTreeMap<String, f64>,
    /// The family of the most likely hypothesis.
    pub map_model: super::HumanModelName,
    /// The credible level of `intervals` (the session's `belief.level`).
    pub level: f64,
    /// Per parameter, the equal-tailed credible interval of its marginal at `level`,
    /// in whole grid cells (a point mass gives its cell, never a zero width).
    #[schema(value_type = Object, example = json!({"desired_velocity": {"lower": 21.1, "upper": 26.1}}))]
    pub intervals: BTreeMap<String, IntervalBounds>,
    /// Per parameter, the standard deviation of its marginal over the grid values.
    #[schema(value_type = Object, example = json!({"desired_velocity": 1.3}))]
    pub sd: BTreeMap<String, f64>,
    /// The model-fit test over the recent observations.
    pub fit: FitReport,
    /// How much the next observation's evidence counts.
    pub evidence: EvidenceWeight,
}

/// A credible interval, in the parameter's unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct IntervalBounds {
    /// Lower end.
    pub lower: f64,
    /// Upper end.
    pub upper: f64,
}

/// The model-fit test (`docs/model.md` §4.5): whether the recent observed actions are
/// what the belief's predictive expects.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FitReport {
    /// The window's length in observations (`belief.fit_window`).
    pub window: u64,
    /// Observations in the window so far.
    pub observations: u64,
    /// The test's p-value; absent until the window holds 10 observations. Under the
    /// model it is uniform, so `p < fit_alarm` happens at most at that rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_value: Option<f64>,
    /// `p_value < belief.fit_alarm`: the model does not explain this human.
    pub flagged: bool,
    /// Observed human actions outside the human action grid's cells, in all.
    pub out_of_grid: u64,
}

/// The evidence weight η of `docs/model.md` §4.6.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EvidenceWeight {
    /// The lag-1 correlation ρ of the AR(1) series whose residuals are worth as much
    /// (τ̂ = (1 + ρ)/(1 − ρ), τ̂ the residuals' integrated autocorrelation time), in
    /// [0, 1).
    pub correlation: f64,
    /// η = min(1, 1/τ̂) with `tempered` evidence, 1 with `independent`.
    pub weight: f64,
}

impl Estimate {
    /// The estimate of `session`'s current belief.
    pub fn of(session: &Session) -> Self {
        let config = session.config();
        let space = &config.space;
        let belief = session.belief();
        let names = || space.axes().iter().map(|a| a.param.name().to_string());
        let named = |values: Vec<f64>| names().zip(values).collect::<BTreeMap<_, _>>();
        let marginals: Vec<Vec<f64>> = (0..space.axes().len())
            .map(|axis| interval::marginal(space, belief.probs(), axis))
            .collect();
        let grids = || space.axes().iter().map(|a| &a.grid).zip(&marginals);
        let fit = session.fit();
        let evidence = session.evidence();
        Self {
            map: named(belief.map_estimate(space)),
            mean: named(belief.mean_estimate(space)),
            models: space
                .families()
                .iter()
                .zip(space.family_masses(belief.probs()))
                .map(|(f, mass)| (f.name().to_string(), mass))
                .collect(),
            map_model: space.family(belief.map_index()).into(),
            level: config.level,
            intervals: names()
                .zip(grids().map(|(g, m)| {
                    let i = interval::credible_interval(g, m, config.level);
                    IntervalBounds {
                        lower: i.lower,
                        upper: i.upper,
                    }
                }))
                .collect(),
            sd: names()
                .zip(grids().map(|(g, m)| interval::standard_deviation(g, m)))
                .collect(),
            fit: FitReport {
                window: config.fit.window as u64,
                observations: fit.observations as u64,
                p_value: fit.p_value,
                flagged: fit.flagged,
                out_of_grid: evidence.out_of_grid,
            },
            evidence: EvidenceWeight {
                correlation: evidence.correlation(),
                weight: session.evidence_weight(),
            },
        }
    }
}
