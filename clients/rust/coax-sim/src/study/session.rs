//! What the study says to and reads from the server about the human model: the one
//! place that builds a study session and the one place that reads the model
//! posterior, including the wire's several-model beliefs and robot speed band.

use std::collections::BTreeMap;

use coax_client::wire;

use crate::coax_robot::SpeedBand;
use crate::paper::{Experiment, PaperConfig};

use super::Scenario;

/// A human-model family the robot may assume.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Model {
    Features,
    Idm,
}

impl Model {
    pub fn name(self) -> &'static str {
        match self {
            Model::Features => "features",
            Model::Idm => "idm",
        }
    }

    fn wire(self) -> wire::HumanModelName {
        match self {
            Model::Features => wire::HumanModelName::Features,
            Model::Idm => wire::HumanModelName::Idm,
        }
    }

    /// Parses `features`, `idm` or `features,idm`; an unknown name is an error
    /// listing the known ones.
    pub fn parse_list(text: &str) -> Result<Vec<Model>, String> {
        let mut out = Vec::new();
        for name in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let m = match name {
                "features" => Model::Features,
                "idm" => Model::Idm,
                other => return Err(format!("unknown model {other:?} (known: features, idm)")),
            };
            if out.contains(&m) {
                return Err(format!("model {name:?} is listed twice"));
            }
            out.push(m);
        }
        if out.is_empty() {
            return Err("no models given (known: features, idm)".into());
        }
        Ok(out)
    }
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
/// that leave it). The
/// estimated parameter, β = 1, the weights of `features` and the fixed IDM fields
/// of `idm` (the paper's human, `coax::model::IdmParams::PAPER`) stay the paper
/// job's. So does the grid, except that scenario 1's drops its point v0 = 0, which
/// the `idm` model cannot hold: 29 values 36/29·k m/s, k = 1…29 (1.24…36), for every
/// model, so that `features`, `idm` and later both share one grid.
pub fn session_config(
    scenario: Scenario,
    models: &[Model],
    band: SpeedBand,
) -> Result<wire::SessionConfig, String> {
    let mut config = base_experiment(scenario).session;
    if scenario == Scenario::Velocity {
        let p = &mut config.parameters[0];
        let step = (p.max - p.min) / (p.count - 1) as f64;
        p.min += step;
        p.count -= 1;
    }
    config.human.model = match models {
        [] => return Err("--models: name at least one model".into()),
        [one] => wire::HumanModels::One(one.wire()),
        several => wire::HumanModels::Several(several.iter().map(|m| m.wire()).collect()),
    };
    config.robot.speed = wire::SpeedBand {
        min: band.min,
        max: Some(band.max),
    };
    Ok(config)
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
        let c = session_config(Scenario::Velocity, &[Model::Idm], band).unwrap();
        assert_eq!(
            c.human.model,
            wire::HumanModels::One(wire::HumanModelName::Idm)
        );
        assert_eq!((c.robot.speed.min, c.robot.speed.max), (15.0, Some(33.0)));
        assert_eq!(c.parameters[0].name, wire::ParameterName::DesiredVelocity);
        let p = &c.parameters[0];
        assert_eq!((p.count, p.max), (29, 36.0));
        assert!((p.min - 36.0 / 29.0).abs() < 1e-12);
        let both =
            session_config(Scenario::Velocity, &[Model::Features, Model::Idm], band).unwrap();
        assert_eq!(
            both.human.model,
            wire::HumanModels::Several(vec![
                wire::HumanModelName::Features,
                wire::HumanModelName::Idm
            ])
        );
        assert!(Model::parse_list("features,idn")
            .unwrap_err()
            .contains("known"));
    }
}
