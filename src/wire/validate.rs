//! Wire input → validated model types, naming every offending field.

use std::borrow::Cow;
use std::fmt::Write as _;
use std::sync::Arc;

use super::checker::Checker;
use super::ValidationErrors;
use super::{
    ActionGrid, BackgroundConfig, BeliefConfig, GridScale, HumanConfig, HumanModels, Observation,
    ParameterGrid, ParameterName, Prior, SessionConfig, SpeedBand, TrafficState, VehicleRole,
    VehicleState,
};
use crate::limits::Limits;
use crate::model::{self, Axis, Belief, Grid, HypothesisSpace, ModelFamily, Param, Role};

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
    c: &mut Checker,
    field: &str,
    band: &SpeedBand,
) -> Option<model::SpeedBand> {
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
    /// The model's session configuration, or every invalid field (listed in the
    /// order of [`SessionConfig::check`]'s steps).
    pub fn validate(&self, limits: &Limits) -> Result<Arc<model::SessionConfig>, ValidationErrors> {
        let mut errors = ValidationErrors::default();
        let pieces = self.check(
            &mut Checker {
                errors: &mut errors,
            },
            limits,
        );
        match pieces.assemble(self) {
            Some(config) if errors.is_empty() => Ok(Arc::new(config)),
            _ => Err(errors),
        }
    }

    /// Every check, each step naming what it refuses: `dt`, `human`, `parameters`,
    /// `background`, `robot`, `belief`.
    fn check(&self, c: &mut Checker, limits: &Limits) -> Pieces {
        if c.positive("dt", self.dt) && self.dt > 10.0 {
            c.errors.push("dt", "must be at most 10 s");
        }
        let (actions, families) = human(c, &self.human, limits);
        let space = families.as_ref().and_then(|families| {
            let axes = parameter_axes(c, &self.parameters, families, limits)?;
            Some(HypothesisSpace::new(axes, families.clone()))
        });
        let background = background(c, &self.background);
        let robot_actions = action_grid(c, "robot.actions", &self.robot.actions, limits);
        let robot_speed = speed_band(c, "robot.speed", &self.robot.speed);
        let fit = belief_settings(c, &self.belief);
        let prior = space
            .as_ref()
            .and_then(|space| prior(c, &self.belief.prior, space.len()));
        Pieces {
            actions,
            families,
            space,
            background,
            robot_actions,
            robot_speed,
            fit,
            prior,
        }
    }
}

/// A session config's checked pieces; `None` where a check failed (and said why).
struct Pieces {
    actions: Option<Grid>,
    families: Option<Vec<ModelFamily>>,
    space: Option<HypothesisSpace>,
    background: model::IdmParams,
    robot_actions: Option<Grid>,
    robot_speed: Option<model::SpeedBand>,
    fit: model::FitSettings,
    prior: Option<Belief>,
}

impl Pieces {
    /// The model's session configuration of `config`, if every piece passed.
    fn assemble(self, config: &SessionConfig) -> Option<model::SessionConfig> {
        Some(model::SessionConfig {
            dt: config.dt,
            space: self.space?,
            human: human_model(&config.human, self.actions?, self.families?),
            robot_actions: self.robot_actions?,
            robot_speed: self.robot_speed?,
            background: self.background,
            prior: self.prior?,
            mixing: config.belief.mixing,
            evidence: config.belief.evidence.into(),
            level: config.belief.level,
            fit: self.fit,
        })
    }
}

/// `human`: its numbers, then its action grid and families, which the session needs
/// (the families also for the parameters' axes).
fn human(
    c: &mut Checker,
    h: &HumanConfig,
    limits: &Limits,
) -> (Option<Grid>, Option<Vec<ModelFamily>>) {
    c.positive("human.rationality", h.rationality);
    let actions = action_grid(c, "human.actions", &h.actions, limits);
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
    let families = families(c, &h.model);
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
    // A family that divides by v0 (`idm`) needs it above 0 even when it is fixed.
    let needs_positive_velocity = families.as_ref().is_some_and(|f| {
        f.iter()
            .any(|&family| Param::DesiredVelocity.must_be_positive_in(family))
    });
    if needs_positive_velocity {
        c.positive("human.desired_velocity", h.desired_velocity);
    }
    (actions, families)
}

/// The model's human of a checked `human`.
fn human_model(h: &HumanConfig, actions: Grid, families: Vec<ModelFamily>) -> model::HumanModel {
    let w = &h.weights;
    model::HumanModel {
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
        actions,
        families,
    }
}

/// `background`: the IDM of the other vehicles.
fn background(c: &mut Checker, bg: &BackgroundConfig) -> model::IdmParams {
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
    model::IdmParams {
        a_max: bg.a_max,
        b: bg.b,
        v0: bg.v0,
        time_gap: bg.time_gap,
        min_gap: bg.min_gap,
        delta: bg.delta,
        b_max: bg.b_max,
    }
}

/// `belief`'s numbers: `mixing` in [0, 1), `level` in [0.5, 0.999], and the
/// model-fit test's window and alarm, which it returns.
fn belief_settings(c: &mut Checker, belief: &BeliefConfig) -> model::FitSettings {
    if c.non_negative("belief.mixing", belief.mixing) && belief.mixing >= 1.0 {
        c.errors.push("belief.mixing", "must be < 1");
    }
    let level = belief.level;
    if c.finite("belief.level", level) && !(0.5..=0.999).contains(&level) {
        c.errors.push(
            "belief.level",
            format!("must be in [0.5, 0.999], got {level}"),
        );
    }
    let window = belief.fit_window;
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
    let alarm = belief.fit_alarm;
    if c.finite("belief.fit_alarm", alarm) && !(alarm > 0.0 && alarm < 1.0) {
        c.errors.push(
            "belief.fit_alarm",
            format!("must be in (0, 1), got {alarm}"),
        );
    }
    model::FitSettings {
        window: window as usize,
        alarm,
    }
}

/// `belief.prior` over |Φ| = `size` hypotheses: uniform, or `size` weights.
fn prior(c: &mut Checker, prior: &Prior, size: usize) -> Option<Belief> {
    match prior {
        Prior::Named(_) => Some(Belief::uniform(size)),
        Prior::Weights(w) if w.len() != size => {
            c.errors.push(
                "belief.prior",
                format!("needs |Φ| = {size} weights, got {}", w.len()),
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
    }
}

fn action_grid(c: &mut Checker, field: &str, g: &ActionGrid, limits: &Limits) -> Option<Grid> {
    c.grid(field, g.min, g.max, g.count, limits.max_actions)
}

/// The estimated parameters' axes: each estimable in every listed family, within
/// each family's restrictions, |Φ| within the limit.
fn parameter_axes(
    c: &mut Checker,
    params: &[ParameterGrid],
    families: &[ModelFamily],
    limits: &Limits,
) -> Option<Vec<Axis>> {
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
        ok &= parameter_name(c, &field, param, families, &axes);
        ok &= parameter_bounds(c, &field, p);
        match parameter_grid(c, &field, p, limits) {
            Some(grid) => {
                ok &= parameter_sign(c, &field, param, &grid, families);
                axes.push(Axis { param, grid });
            }
            None => ok = false,
        }
    }
    (ok && hypothesis_count(c, &axes, families.len(), limits)).then_some(axes)
}

/// `parameters[i].name`: a field of every listed family, and not estimated twice.
fn parameter_name(
    c: &mut Checker,
    field: &str,
    param: Param,
    families: &[ModelFamily],
    axes: &[Axis],
) -> bool {
    let mut ok = true;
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
    if axes.iter().any(|a| a.param == param) {
        c.errors.push(
            format!("{field}.name"),
            format!("`{}` is estimated twice", param.name()),
        );
        ok = false;
    }
    ok
}

/// `parameters[i].min` and `.max` within the parameter's range (a value that is not
/// finite is the grid's to name).
fn parameter_bounds(c: &mut Checker, field: &str, p: &ParameterGrid) -> bool {
    let range = super::ranges::parameter_range(param_of(p.name).name());
    let mut ok = true;
    for (end, x) in [("min", p.min), ("max", p.max)] {
        if x.is_finite()
            && !super::ranges::check_range(&format!("{field}.{end}"), x, range, c.errors)
        {
            ok = false;
        }
    }
    ok
}

/// `parameters[i]`'s grid, linear or log-spaced.
fn parameter_grid(
    c: &mut Checker,
    field: &str,
    p: &ParameterGrid,
    limits: &Limits,
) -> Option<Grid> {
    let grid = c.grid(field, p.min, p.max, p.count, limits.max_hypotheses)?;
    match p.scale {
        GridScale::Linear => Some(grid),
        GridScale::Log => match Grid::log_spaced(grid.min(), grid.max(), grid.len()) {
            Ok(g) => Some(g),
            Err(e) => {
                c.errors.push(format!("{field}.min"), e.to_string());
                None
            }
        },
    }
}

/// A grid's sign: above 0 where a listed family divides by the parameter, else ≥ 0.
fn parameter_sign(
    c: &mut Checker,
    field: &str,
    param: Param,
    grid: &Grid,
    families: &[ModelFamily],
) -> bool {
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
        return false;
    }
    if needs_positive.is_none() && grid.min() < 0.0 {
        c.errors.push(
            format!("{field}.min"),
            format!("`{}` must be ≥ 0", param.name()),
        );
        return false;
    }
    true
}

/// |Φ| = families × the axes' sizes within `--max-hypotheses`.
fn hypothesis_count(c: &mut Checker, axes: &[Axis], families: usize, limits: &Limits) -> bool {
    let size = axes
        .iter()
        .try_fold(families, |n, a| n.checked_mul(a.grid.len()))
        .unwrap_or(usize::MAX);
    if size > limits.max_hypotheses {
        c.errors.push(
            "parameters",
            format!(
                "|Φ| = {size} hypotheses exceeds the server's limit of {}",
                limits.max_hypotheses
            ),
        );
        return false;
    }
    true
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
        // One path buffer for every field of every vehicle: the paths are the
        // checks' keys (ranges), so they are built even when nothing fails.
        let mut path = String::with_capacity(field.len() + 32);
        let vehicles: Vec<_> = self
            .vehicles
            .iter()
            .enumerate()
            .map(|(i, v)| {
                path.clear();
                let _ = write!(path, "{field}.vehicles[{i}]");
                vehicle(&mut c, &mut path, v)
            })
            .collect();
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

/// `vehicles[i]` at `path`: its id and lane, position, speed and length. Each
/// field's path is `path` with its name appended; `path` is left as it was.
fn vehicle(c: &mut Checker, path: &mut String, v: &VehicleState) -> model::Vehicle {
    let len = path.len();
    let field = |path: &mut String, name: &str| {
        path.truncate(len);
        path.push('.');
        path.push_str(name);
    };
    field(path, "id");
    super::ranges::check_id(path, &v.id, c.errors);
    field(path, "lane");
    super::ranges::check_lane(path, v.lane, c.errors);
    field(path, "x");
    c.finite(path, v.x);
    field(path, "v");
    c.non_negative(path, v.v);
    field(path, "length");
    c.non_negative(path, v.length);
    path.truncate(len);
    model::Vehicle {
        role: match v.role {
            VehicleRole::Robot => Role::Robot,
            VehicleRole::Human => Role::Human,
            VehicleRole::Background => Role::Background,
        },
        lane: v.lane,
        x: v.x,
        v: v.v,
        length: v.length,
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
        let prefix = |name: &'static str| -> Cow<'static, str> {
            if field.is_empty() {
                Cow::Borrowed(name)
            } else {
                Cow::Owned(format!("{field}.{name}"))
            }
        };
        let state = self.state.check_into(&prefix("state"), limits, errors);
        let before = errors.0.len();
        super::ranges::check_step(&prefix("step"), self.step, errors);
        let mut ok = errors.0.len() == before;
        let mut c = Checker { errors };
        for (name, a) in [
            ("robot_action", self.robot_action),
            ("human_action", self.human_action),
        ] {
            ok &= action(&mut c, &prefix(name), name, a, limits);
        }
        let state = state.filter(|_| ok)?;
        Some(model::Observation {
            step: self.step,
            state,
            robot_action: self.robot_action,
            human_action: self.human_action,
        })
    }
}

/// An observed acceleration at `field`: finite, at most `--max-abs-action` in size.
fn action(c: &mut Checker, field: &str, name: &str, a: f64, limits: &Limits) -> bool {
    if !c.finite(field, a) {
        return false;
    }
    if a.abs() > limits.max_abs_action {
        c.errors.push(
            field,
            format!("|{name}| must be at most {} m/s²", limits.max_abs_action),
        );
        return false;
    }
    true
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
