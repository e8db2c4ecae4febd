//! Wire input → validated model types, naming every offending field.

use std::sync::Arc;

use super::ValidationErrors;
use super::{
    ActionGrid, GridScale, HumanModels, Observation, ParameterName, Prior, SessionConfig,
    SpeedBand, TrafficState, VehicleRole,
};
use crate::limits::Limits;
use crate::model::{self, Axis, Belief, Grid, HypothesisSpace, ModelFamily, Param, Role};

/// Checks for one number; each records an error under `field` and returns whether
/// the value passed, so that dependent checks can be skipped.
struct Checker<'a> {
    errors: &'a mut ValidationErrors,
}

impl Checker<'_> {
    fn finite(&mut self, field: &str, x: f64) -> bool {
        if x.is_finite() {
            super::ranges::check_range(field, x, super::ranges::physical_range(field), self.errors)
        } else {
            self.errors.push(field, "must be a finite number");
            false
        }
    }

    fn positive(&mut self, field: &str, x: f64) -> bool {
        if !self.finite(field, x) {
            return false;
        }
        if x > 0.0 {
            true
        } else {
            self.errors.push(field, format!("must be > 0, got {x}"));
            false
        }
    }

    fn non_negative(&mut self, field: &str, x: f64) -> bool {
        if !self.finite(field, x) {
            return false;
        }
        if x >= 0.0 {
            true
        } else {
            self.errors.push(field, format!("must be ≥ 0, got {x}"));
            false
        }
    }

    /// A grid with `count` in `1..=max_count`.
    fn grid(
        &mut self,
        field: &str,
        min: f64,
        max: f64,
        count: u64,
        max_count: usize,
    ) -> Option<Grid> {
        let ok_min = self.finite(&format!("{field}.min"), min);
        let ok_max = self.finite(&format!("{field}.max"), max);
        if count == 0 {
            self.errors
                .push(format!("{field}.count"), "must be at least 1");
            return None;
        }
        if count > max_count as u64 {
            self.errors.push(
                format!("{field}.count"),
                format!("must be at most {max_count} (the server's limit), got {count}"),
            );
            return None;
        }
        if !(ok_min && ok_max) {
            return None;
        }
        match Grid::new(min, max, count as usize) {
            Ok(g) => Some(g),
            Err(e) => {
                self.errors.push(field, e.to_string());
                None
            }
        }
    }
}

/// `human.model` → the listed families: at least one, none twice.
fn families(c: &mut Checker, models: &HumanModels) -> Option<Vec<ModelFamily>> {
    let names = models.names();
    if names.is_empty() {
        c.errors.push("human.model", "list at least one model");
        return None;
    }
    let mut out: Vec<ModelFamily> = Vec::with_capacity(names.len());
    for (i, &name) in names.iter().enumerate() {
        let family = ModelFamily::from(name);
        if out.contains(&family) {
            c.errors.push(
                format!("human.model[{i}]"),
                format!("`{}` is listed twice", family.name()),
            );
            return None;
        }
        out.push(family);
    }
    Some(out)
}

/// A speed band at `field` (`robot.speed`, or a plan's `robot_speed`): `min` finite
/// and ≥ 0, `max` (if any) finite and ≥ `min`.
pub(super) fn speed_band(
    errors: &mut ValidationErrors,
    field: &str,
    band: &SpeedBand,
) -> Option<model::SpeedBand> {
    let mut c = Checker { errors };
    let ok_min = c.non_negative(&format!("{field}.min"), band.min);
    let max = match band.max {
        None => f64::INFINITY,
        Some(max) => {
            if !c.finite(&format!("{field}.max"), max) {
                return None;
            }
            if ok_min && max < band.min {
                c.errors.push(
                    format!("{field}.max"),
                    format!("must be ≥ {field}.min ({}), got {max}", band.min),
                );
                return None;
            }
            max
        }
    };
    ok_min.then_some(model::SpeedBand { min: band.min, max })
}

fn param_of(name: ParameterName) -> Param {
    match name {
        ParameterName::DesiredVelocity => Param::DesiredVelocity,
        ParameterName::DesiredHeadway => Param::DesiredHeadway,
        ParameterName::TimeGap => Param::TimeGap,
        ParameterName::MinGap => Param::MinGap,
        ParameterName::AMax => Param::AMax,
        ParameterName::B => Param::B,
        ParameterName::Rationality => Param::Rationality,
    }
}

impl SessionConfig {
    /// The model's session configuration, or every invalid field.
    pub fn validate(&self, limits: &Limits) -> Result<Arc<model::SessionConfig>, ValidationErrors> {
        let mut errors = ValidationErrors::default();
        let mut c = Checker {
            errors: &mut errors,
        };
        if c.positive("dt", self.dt) && self.dt > 10.0 {
            c.errors.push("dt", "must be at most 10 s");
        }

        let h = &self.human;
        c.positive("human.rationality", h.rationality);
        let actions = action_grid(&mut c, "human.actions", &h.actions, limits);
        let w = &h.weights;
        for (name, x) in [
            ("speed", w.speed),
            ("accel", w.accel),
            ("headway", w.headway),
            ("safety", w.safety),
            ("following", w.following),
        ] {
            c.non_negative(&format!("human.weights.{name}"), x);
        }
        let families = families(&mut c, &h.model);
        // A family that divides by v0 (`idm`) needs it above 0 even when it is fixed.
        let needs_positive_velocity = families.as_ref().is_some_and(|f| {
            f.iter()
                .any(|&family| Param::DesiredVelocity.must_be_positive_in(family))
        });
        for (name, x) in [
            ("desired_velocity", h.desired_velocity),
            ("desired_headway", h.desired_headway),
            ("min_gap", h.min_gap),
            ("time_gap", h.time_gap),
            ("b_max", h.b_max),
        ] {
            c.non_negative(&format!("human.{name}"), x);
        }
        for (name, x) in [("a_max", h.a_max), ("b", h.b), ("delta", h.delta)] {
            c.positive(&format!("human.{name}"), x);
        }
        if needs_positive_velocity {
            c.positive("human.desired_velocity", h.desired_velocity);
        }

        let axes = families
            .as_ref()
            .and_then(|f| parameter_axes(&mut c, self, f, limits));

        let bg = &self.background;
        for (name, x) in [
            ("a_max", bg.a_max),
            ("b", bg.b),
            ("v0", bg.v0),
            ("delta", bg.delta),
        ] {
            c.positive(&format!("background.{name}"), x);
        }
        for (name, x) in [
            ("time_gap", bg.time_gap),
            ("min_gap", bg.min_gap),
            ("b_max", bg.b_max),
        ] {
            c.non_negative(&format!("background.{name}"), x);
        }
        let robot_actions = action_grid(&mut c, "robot.actions", &self.robot.actions, limits);
        let robot_speed = speed_band(c.errors, "robot.speed", &self.robot.speed);

        let mixing = self.belief.mixing;
        if c.non_negative("belief.mixing", mixing) && mixing >= 1.0 {
            c.errors.push("belief.mixing", "must be < 1");
        }
        let level = self.belief.level;
        if c.finite("belief.level", level) && !(0.5..=0.999).contains(&level) {
            c.errors.push(
                "belief.level",
                format!("must be in [0.5, 0.999], got {level}"),
            );
        }
        let window = self.belief.fit_window;
        let window_range =
            model::FitSettings::MIN_OBSERVATIONS as u64..=model::FitSettings::MAX_WINDOW as u64;
        if !window_range.contains(&window) {
            c.errors.push(
                "belief.fit_window",
                format!(
                    "must be in [{}, {}], got {window}",
                    window_range.start(),
                    window_range.end()
                ),
            );
        }
        let alarm = self.belief.fit_alarm;
        if c.finite("belief.fit_alarm", alarm) && !(alarm > 0.0 && alarm < 1.0) {
            c.errors.push(
                "belief.fit_alarm",
                format!("must be in (0, 1), got {alarm}"),
            );
        }
        let space = axes.map(|axes| HypothesisSpace::new(axes, families.clone().expect("checked")));
        let prior = space.as_ref().and_then(|space| match &self.belief.prior {
            Prior::Named(_) => Some(Belief::uniform(space.len())),
            Prior::Weights(w) if w.len() != space.len() => {
                c.errors.push(
                    "belief.prior",
                    format!("needs |Φ| = {} weights, got {}", space.len(), w.len()),
                );
                None
            }
            Prior::Weights(w) => match Belief::from_weights(w) {
                Ok(b) => Some(b),
                Err(e) => {
                    c.errors.push("belief.prior", e.to_string());
                    None
                }
            },
        });

        errors.into_result(|| {
            let families = families.expect("checked");
            Arc::new(model::SessionConfig {
                dt: self.dt,
                space: space.expect("checked"),
                human: model::HumanModel {
                    weights: model::FeatureWeights {
                        speed: w.speed,
                        accel: w.accel,
                        headway: w.headway,
                        safety: w.safety,
                        following: w.following,
                    },
                    params: model::HumanParams {
                        family: families[0],
                        desired_velocity: h.desired_velocity,
                        desired_headway: h.desired_headway,
                        min_gap: h.min_gap,
                        time_gap: h.time_gap,
                        a_max: h.a_max,
                        b: h.b,
                        delta: h.delta,
                        b_max: h.b_max,
                        rationality: h.rationality,
                    },
                    actions: actions.expect("checked"),
                    families,
                },
                robot_actions: robot_actions.expect("checked"),
                robot_speed: robot_speed.expect("checked"),
                background: model::IdmParams {
                    a_max: bg.a_max,
                    b: bg.b,
                    v0: bg.v0,
                    time_gap: bg.time_gap,
                    min_gap: bg.min_gap,
                    delta: bg.delta,
                    b_max: bg.b_max,
                },
                prior: prior.expect("checked"),
                mixing,
                evidence: self.belief.evidence.into(),
                level,
                fit: model::FitSettings {
                    window: window as usize,
                    alarm,
                },
            })
        })
    }
}

fn action_grid(c: &mut Checker, field: &str, g: &ActionGrid, limits: &Limits) -> Option<Grid> {
    c.grid(field, g.min, g.max, g.count, limits.max_actions)
}

/// The estimated parameters' axes: each estimable in every listed family, within
/// each family's restrictions, |Φ| within the limit.
fn parameter_axes(
    c: &mut Checker,
    config: &SessionConfig,
    families: &[ModelFamily],
    limits: &Limits,
) -> Option<Vec<Axis>> {
    let params = &config.parameters;
    if params.is_empty() {
        c.errors
            .push("parameters", "estimate at least one parameter");
        return None;
    }
    if params.len() > limits.max_parameters {
        c.errors.push(
            "parameters",
            format!(
                "at most {} estimated parameters, got {}",
                limits.max_parameters,
                params.len()
            ),
        );
        return None;
    }
    let mut axes = Vec::with_capacity(params.len());
    let mut ok = true;
    for (i, p) in params.iter().enumerate() {
        let field = format!("parameters[{i}]");
        let param = param_of(p.name);
        if let Some(f) = families.iter().find(|&&f| !param.is_estimable_in(f)) {
            c.errors.push(
                format!("{field}.name"),
                format!(
                    "`{}` is not a field of the `{}` model",
                    param.name(),
                    f.name()
                ),
            );
            ok = false;
        }
        if axes.iter().any(|a: &Axis| a.param == param) {
            c.errors.push(
                format!("{field}.name"),
                format!("`{}` is estimated twice", param.name()),
            );
            ok = false;
        }
        let range = super::ranges::parameter_range(param_of(p.name).name());
        for (end, x) in [("min", p.min), ("max", p.max)] {
            if x.is_finite()
                && !super::ranges::check_range(&format!("{field}.{end}"), x, range, c.errors)
            {
                ok = false;
            }
        }
        let grid = c
            .grid(&field, p.min, p.max, p.count, limits.max_hypotheses)
            .and_then(|grid| match p.scale {
                GridScale::Linear => Some(grid),
                GridScale::Log => match Grid::log_spaced(grid.min(), grid.max(), grid.len()) {
                    Ok(g) => Some(g),
                    Err(e) => {
                        c.errors.push(format!("{field}.min"), e.to_string());
                        None
                    }
                },
            });
        match grid {
            Some(grid) => {
                let needs_positive = families.iter().find(|&&f| param.must_be_positive_in(f));
                if let Some(family) = needs_positive.filter(|_| grid.min() <= 0.0) {
                    c.errors.push(
                        format!("{field}.min"),
                        format!(
                            "`{}` must stay above 0 in the {} model",
                            param.name(),
                            family.name()
                        ),
                    );
                    ok = false;
                }
                if needs_positive.is_none() && grid.min() < 0.0 {
                    c.errors.push(
                        format!("{field}.min"),
                        format!("`{}` must be ≥ 0", param.name()),
                    );
                    ok = false;
                }
                axes.push(Axis { param, grid });
            }
            None => ok = false,
        }
    }
    if !ok {
        return None;
    }
    let size = axes
        .iter()
        .try_fold(families.len(), |n, a| n.checked_mul(a.grid.len()))
        .unwrap_or(usize::MAX);
    if size > limits.max_hypotheses {
        c.errors.push(
            "parameters",
            format!(
                "|Φ| = {size} hypotheses exceeds the server's limit of {}",
                limits.max_hypotheses
            ),
        );
        return None;
    }
    Some(axes)
}

impl TrafficState {
    /// The model's state; `field` is this state's path in the request.
    pub fn validate(&self, field: &str, limits: &Limits) -> Result<model::State, ValidationErrors> {
        let mut errors = ValidationErrors::default();
        self.check_into(field, limits, &mut errors).ok_or(errors)
    }

    fn check_into(
        &self,
        field: &str,
        limits: &Limits,
        errors: &mut ValidationErrors,
    ) -> Option<model::State> {
        let before = errors.0.len();
        if self.vehicles.len() > limits.max_vehicles {
            errors.push(
                format!("{field}.vehicles"),
                format!(
                    "at most {} vehicles, got {}",
                    limits.max_vehicles,
                    self.vehicles.len()
                ),
            );
            return None;
        }
        let mut c = Checker { errors };
        let mut vehicles = Vec::with_capacity(self.vehicles.len());
        for (i, v) in self.vehicles.iter().enumerate() {
            let f = format!("{field}.vehicles[{i}]");
            super::ranges::check_id(&format!("{f}.id"), &v.id, c.errors);
            super::ranges::check_lane(&format!("{f}.lane"), v.lane, c.errors);
            c.finite(&format!("{f}.x"), v.x);
            c.non_negative(&format!("{f}.v"), v.v);
            c.non_negative(&format!("{f}.length"), v.length);
            vehicles.push(model::Vehicle {
                role: match v.role {
                    VehicleRole::Robot => Role::Robot,
                    VehicleRole::Human => Role::Human,
                    VehicleRole::Background => Role::Background,
                },
                lane: v.lane,
                x: v.x,
                v: v.v,
                length: v.length,
            });
        }
        match model::State::new(vehicles) {
            Ok(s) if errors.0.len() == before => Some(s),
            Ok(_) => None,
            Err(e) => {
                errors.push(format!("{field}.vehicles"), e.to_string());
                None
            }
        }
    }
}

impl Observation {
    /// The model's observation; `field` is this observation's path in the request
    /// (empty for a body that is the observation itself).
    pub fn validate(
        &self,
        field: &str,
        limits: &Limits,
    ) -> Result<model::Observation, ValidationErrors> {
        let mut errors = ValidationErrors::default();
        let o = self.check_into(field, limits, &mut errors);
        o.ok_or(errors)
    }

    fn check_into(
        &self,
        field: &str,
        limits: &Limits,
        errors: &mut ValidationErrors,
    ) -> Option<model::Observation> {
        let prefix = |name: &str| {
            if field.is_empty() {
                name.to_string()
            } else {
                format!("{field}.{name}")
            }
        };
        let state = self.state.check_into(&prefix("state"), limits, errors);
        let before = errors.0.len();
        super::ranges::check_step(&prefix("step"), self.step, errors);
        let mut ok = state.is_some() && errors.0.len() == before;
        for (name, a) in [
            ("robot_action", self.robot_action),
            ("human_action", self.human_action),
        ] {
            let mut c = Checker {
                errors: &mut *errors,
            };
            if !c.finite(&prefix(name), a) {
                ok = false;
            } else if a.abs() > limits.max_abs_action {
                errors.push(
                    prefix(name),
                    format!("|{name}| must be at most {} m/s²", limits.max_abs_action),
                );
                ok = false;
            }
        }
        ok.then(|| model::Observation {
            step: self.step,
            state: state.expect("checked"),
            robot_action: self.robot_action,
            human_action: self.human_action,
        })
    }
}

/// Validates a batch of observations (`observations[i]…` paths).
pub fn validate_batch(
    batch: &[Observation],
    limits: &Limits,
) -> Result<Vec<model::Observation>, ValidationErrors> {
    let mut errors = ValidationErrors::default();
    if batch.is_empty() {
        errors.push("observations", "a batch needs at least one observation");
        return Err(errors);
    }
    if batch.len() > limits.max_batch {
        errors.push(
            "observations",
            format!(
                "at most {} observations per batch, got {}",
                limits.max_batch,
                batch.len()
            ),
        );
        return Err(errors);
    }
    let out: Vec<_> = batch
        .iter()
        .enumerate()
        .filter_map(|(i, o)| o.check_into(&format!("observations[{i}]"), limits, &mut errors))
        .collect();
    errors.into_result(|| out)
}
