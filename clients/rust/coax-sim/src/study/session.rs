//! What the study says to and reads from the server about the human model: the one
//! place that builds a study session and the one place that reads the model
//! posterior, including the wire's several-model beliefs and robot speed band.

use std::collections::BTreeMap;

use coax_client::wire;

use crate::coax_robot::SpeedBand;
use crate::paper::{Experiment, PaperConfig};

use super::interval::Cells;
use super::Scenario;

/// Values per nuisance grid of `--estimate`.
pub const NUISANCE_COUNT: u64 = 5;

/// One estimated parameter of a study session: its wire name, its grid as the
/// session gives it and its cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimated {
    pub name: String,
    /// The session's grid, as JSON (a log grid carries `"scale": "log"`).
    pub grid: serde_json::Value,
    pub cells: Cells,
}

impl Estimated {
    fn new(name: &str, min: f64, max: f64, count: u64, log: bool) -> Self {
        let mut grid = serde_json::json!({"name": name, "min": min, "max": max, "count": count});
        if log {
            grid["scale"] = "log".into();
        }
        let values = (0..count)
            .map(|k| {
                let f = if count < 2 {
                    0.0
                } else {
                    k as f64 / (count - 1) as f64
                };
                if log {
                    min * (max / min).powf(f)
                } else {
                    min + f * (max - min)
                }
            })
            .collect();
        Self {
            name: name.to_string(),
            grid,
            cells: Cells { values, log },
        }
    }

    /// The grid of a nuisance parameter `--estimate` names, in `scenario`: its values
    /// span the population's range of it ([`super::population`]), 5 of them;
    /// `rationality` 0.1…10 on a log grid. A name the population does not draw, or
    /// the scenario's estimated parameter, is an error listing the known ones.
    pub fn nuisance(scenario: Scenario, name: &str) -> Result<Self, String> {
        let n = NUISANCE_COUNT;
        let known = match scenario {
            Scenario::Velocity => "time_gap, a_max, b, rationality",
            Scenario::Headway => "a_max, b, rationality",
        };
        Ok(match (scenario, name) {
            (Scenario::Velocity, "time_gap") => Self::new(name, 1.0, 2.0, n, false),
            (_, "a_max") => Self::new(name, 0.6, 1.2, n, false),
            (_, "b") => Self::new(name, 1.2, 2.0, n, false),
            (_, "rationality") => Self::new(name, 0.1, 10.0, n, true),
            _ => {
                return Err(format!(
                    "--estimate {name:?}: not a nuisance parameter of {} (known: {known})",
                    scenario.name()
                ))
            }
        })
    }
}

/// A human-model family the robot may assume: the server's list of families.
pub type Model = coax::model::ModelFamily;

/// Parses comma-separated family names (`features,idm`); an unknown name is an error
/// listing the known ones.
pub fn parse_models(text: &str) -> Result<Vec<Model>, String> {
    let known = || Model::NAMES.join(", ");
    let mut out = Vec::new();
    for name in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let m = Model::from_name(name)
            .ok_or_else(|| format!("unknown model {name:?} (known: {})", known()))?;
        if out.contains(&m) {
            return Err(format!("model {name:?} is listed twice"));
        }
        out.push(m);
    }
    if out.is_empty() {
        return Err(format!("no models given (known: {})", known()));
    }
    Ok(out)
}

/// The paper job's experiment a study scenario starts from: scenario 1 `velocity`
/// (`features`, `desired_velocity` 0…36 m/s in 30), scenario 2 `headway` (`idm`,
/// `time_gap` 0.5…3.4 s in 30).
pub fn base_experiment(scenario: Scenario) -> Experiment {
    let paper = PaperConfig::default();
    match scenario {
        Scenario::Velocity => paper.velocity,
        Scenario::Headway => paper.headway,
    }
}

/// The session of a study run: the paper job's session for `scenario`, with the
/// robot assuming `models` and keeping to the speed `band` (the server refuses plans
/// that leave it) and the server's default belief settings (tempered evidence,
/// where the paper job asks for the paper's recursion). The estimated parameter, β = 1, the weights of `features` and the fixed IDM fields
/// of `idm` (the paper's human, `coax::model::IdmParams::PAPER`) stay the paper
/// job's. So does the grid, except that scenario 1's drops its point v0 = 0, which
/// the `idm` model cannot hold: 29 values 36/29·k m/s, k = 1…29 (1.24…36), for every
/// model, so that `features`, `idm` and later both share one grid.
///
/// Every `nuisance` parameter is estimated jointly after it ([`Estimated::nuisance`]);
/// the grids come back as [`Estimated`], the scenario's parameter first.
pub fn session_config(
    scenario: Scenario,
    models: &[Model],
    band: SpeedBand,
    nuisance: &[String],
) -> Result<(wire::SessionConfig, Vec<Estimated>), String> {
    let mut config = base_experiment(scenario).session;
    // The belief a user gets (the paper job asks for the paper's recursion).
    config.belief = wire::BeliefConfig::default();
    if scenario == Scenario::Velocity {
        let p = &mut config.parameters[0];
        let step = (p.max - p.min) / (p.count - 1) as f64;
        p.min += step;
        p.count -= 1;
    }
    let p = &config.parameters[0];
    let mut estimated = vec![Estimated::new(
        scenario.parameter(),
        p.min,
        p.max,
        p.count,
        false,
    )];
    for name in nuisance {
        if estimated.iter().any(|e| &e.name == name) {
            return Err(format!("--estimate {name:?} is listed twice"));
        }
        let e = Estimated::nuisance(scenario, name)?;
        let grid = serde_json::from_value(e.grid.clone()).map_err(|err| {
            format!(
                "--estimate {name:?}: this build's wire does not take {}: {err}",
                e.grid
            )
        })?;
        config.parameters.push(grid);
        estimated.push(e);
    }
    config.human.model = match models {
        [] => return Err("--models: name at least one model".into()),
        [one] => wire::HumanModels::One((*one).into()),
        several => wire::HumanModels::Several(several.iter().map(|&m| m.into()).collect()),
    };
    config.robot.speed = wire::SpeedBand {
        min: band.min,
        max: Some(band.max),
    };
    Ok((config, estimated))
}

/// `config` with `key.path=value` overrides applied to its JSON (`--set`); a key the
/// config does not have is an error that names it.
pub fn with_overrides(
    config: wire::SessionConfig,
    sets: &[String],
) -> Result<wire::SessionConfig, String> {
    if sets.is_empty() {
        return Ok(config);
    }
    let mut value = serde_json::to_value(&config).map_err(|e| e.to_string())?;
    for set in sets {
        crate::overrides::apply(&mut value, set).map_err(|e| format!("--set {set:?}: {e}"))?;
    }
    serde_json::from_value(value).map_err(|e| format!("--set: the session config: {e}"))
}

/// The server's credible-interval level when a session names none (WIRE25).
pub const DEFAULT_LEVEL: f64 = 0.9;

/// The credible intervals' level of a session: its `belief.level`, read from its
/// JSON so that a server without one (before WIRE25) gives [`DEFAULT_LEVEL`].
pub fn level(config: &wire::SessionConfig) -> f64 {
    serde_json::to_value(config)
        .ok()
        .and_then(|c| c.pointer("/belief/level").and_then(|l| l.as_f64()))
        .unwrap_or(DEFAULT_LEVEL)
}

/// The posterior mass per model of a session's answer (a session view or an
/// observation answer's estimate), keyed by model name.
pub fn model_posterior(models: &[Model], estimate: &wire::Estimate) -> BTreeMap<String, f64> {
    models
        .iter()
        .map(|m| {
            let mass = estimate.models.get(m.name()).copied().unwrap_or(f64::NAN);
            (m.name().to_string(), mass)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_session_assumes_the_listed_models_inside_the_band() {
        let band = super::super::policy::band(Scenario::Velocity);
        let (c, estimated) = session_config(Scenario::Velocity, &[Model::Idm], band, &[]).unwrap();
        assert_eq!(estimated.len(), 1);
        assert_eq!(estimated[0].cells.values.len(), 29);
        assert_eq!(
            c.human.model,
            wire::HumanModels::One(wire::HumanModelName::Idm)
        );
        assert_eq!((c.robot.speed.min, c.robot.speed.max), (15.0, Some(33.0)));
        assert_eq!(c.parameters[0].name, wire::ParameterName::DesiredVelocity);
        let p = &c.parameters[0];
        assert_eq!((p.count, p.max), (29, 36.0));
        assert!((p.min - 36.0 / 29.0).abs() < 1e-12);
        let (both, _) = session_config(
            Scenario::Velocity,
            &[Model::Features, Model::Idm],
            band,
            &[],
        )
        .unwrap();
        assert_eq!(
            both.human.model,
            wire::HumanModels::Several(vec![
                wire::HumanModelName::Features,
                wire::HumanModelName::Idm
            ])
        );
        assert!(parse_models("features,idn").unwrap_err().contains("known"));
    }

    #[test]
    fn overrides_change_the_session_and_name_an_unknown_key() {
        let band = super::super::policy::band(Scenario::Velocity);
        let (c, _) = session_config(Scenario::Velocity, &[Model::Idm], band, &[]).unwrap();
        let tempered =
            with_overrides(c.clone(), &["belief.evidence=tempered".to_string()]).unwrap();
        assert_eq!(
            serde_json::to_value(&tempered).unwrap()["belief"]["evidence"],
            "tempered"
        );
        let err = with_overrides(c, &["belief.evidense=tempered".to_string()]).unwrap_err();
        assert!(err.contains("belief.evidense"), "{err}");
    }

    #[test]
    fn nuisance_grids_span_the_populations_ranges() {
        let band = super::super::policy::band(Scenario::Velocity);
        let (c, estimated) = session_config(
            Scenario::Velocity,
            &[Model::Idm],
            band,
            &["time_gap".into()],
        )
        .unwrap();
        assert_eq!(c.parameters.len(), 2);
        assert_eq!(c.parameters[1].name, wire::ParameterName::TimeGap);
        assert_eq!((c.parameters[1].min, c.parameters[1].max), (1.0, 2.0));
        assert_eq!(estimated[1].cells.values, vec![1.0, 1.25, 1.5, 1.75, 2.0]);
        let log = Estimated::nuisance(Scenario::Velocity, "rationality").unwrap();
        let v = &log.cells.values;
        assert!(
            (v[0] - 0.1).abs() < 1e-12 && (v[2] - 1.0).abs() < 1e-12 && (v[4] - 10.0).abs() < 1e-9
        );
        assert_eq!(log.grid["scale"], "log");
        let err = Estimated::nuisance(Scenario::Headway, "time_gap").unwrap_err();
        assert!(err.contains("a_max, b, rationality"), "{err}");
        let band = super::super::policy::band(Scenario::Headway);
        let twice = ["a_max".to_string(), "a_max".to_string()];
        assert!(
            session_config(Scenario::Headway, &[Model::Idm], band, &twice)
                .unwrap_err()
                .contains("twice")
        );
    }
}
