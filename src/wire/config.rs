//! The session configuration on the wire. Each default is the model's constant
//! (`crate::model`), stated there once; the OpenAPI `default`s are taken from these
//! types' `Default` impls (utoipa does so for a `#[serde(default)]` struct's fields).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::model;

/// A session's configuration (`docs/model.md` §6). Every field but `parameters` has a
/// default; `GET /v1/sessions/{id}` returns the effective configuration with all of them
/// filled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "dt": 0.1,
    "parameters": [{"name": "desired_velocity", "min": 10.0, "max": 36.0, "count": 27}],
    "human": {"model": ["features", "idm"]}
}))]
pub struct SessionConfig {
    /// Step length of the robot's observations and of planning, s.
    #[serde(default = "default_dt")]
    #[schema(default = default_dt, example = 0.1)]
    pub dt: f64,
    /// The estimated parameters (one or two); Φ is their grids' Cartesian product,
    /// row-major, the first parameter varying slowest.
    #[schema(min_items = 1)]
    pub parameters: Vec<ParameterGrid>,
    /// The human model the belief is over.
    #[serde(default)]
    pub human: HumanConfig,
    /// The robot's actions and speed band.
    #[serde(default)]
    pub robot: RobotConfig,
    /// How the background vehicles drive.
    #[serde(default)]
    pub background: BackgroundConfig,
    /// The prior and the mixing rate.
    #[serde(default)]
    pub belief: BeliefConfig,
}

fn default_dt() -> f64 {
    model::SessionConfig::DEFAULT_DT
}

/// An estimated parameter's grid: values `min + k·(max − min)/(count − 1)`, or
/// `min·(max/min)^(k/(count − 1))` with `"scale": "log"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ParameterGrid {
    /// Which field of the human model the grid is over.
    pub name: ParameterName,
    /// Smallest value, in the parameter's unit.
    pub min: f64,
    /// Largest value, in the parameter's unit.
    pub max: f64,
    /// Number of grid values (≥ 1; 1 gives `min`).
    pub count: u64,
    /// How the values are spaced: `linear` (default) or `log` (needs `min > 0`).
    #[serde(default)]
    pub scale: GridScale,
}

/// How a parameter grid's values are spaced (`docs/model.md` §1.2).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GridScale {
    /// Evenly spaced.
    #[default]
    Linear,
    /// Evenly spaced in the logarithm: a constant ratio between neighbours.
    Log,
}

/// An estimable field of the human model (`docs/model.md` §1.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ParameterName {
    /// m/s, every family.
    DesiredVelocity,
    /// m, `features` only.
    DesiredHeadway,
    /// s, every family.
    TimeGap,
    /// m, every family.
    MinGap,
    /// m/s², `idm` only.
    AMax,
    /// m/s², `idm` only.
    B,
    /// The Boltzmann rationality β (dimensionless, > 0), every model; a log-spaced
    /// grid (`"scale": "log"`) suits it.
    Rationality,
}

/// A uniform grid of accelerations, m/s².
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ActionGrid {
    /// m/s².
    pub min: f64,
    /// m/s².
    pub max: f64,
    /// Number of actions (≥ 1).
    pub count: u64,
}

/// The human model the robot holds (`docs/model.md` §3.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct HumanConfig {
    /// Boltzmann rationality β > 0.
    pub rationality: f64,
    /// The human's action grid U^H, m/s². Default −4…2 in 25 steps of 0.25.
    pub actions: ActionGrid,
    /// The model family, or several distinct ones when the robot does not know which
    /// describes the human either: Φ then holds every grid point once per family, in
    /// the order listed, and the estimate's `models` is each family's posterior.
    #[schema(example = json!(["features", "idm"]))]
    pub model: HumanModels,
    /// Weights of the `features` utility (ignored by `idm`).
    pub weights: FeatureWeights,
    /// V, or IDM's v0, m/s.
    pub desired_velocity: f64,
    /// G, m.
    pub desired_headway: f64,
    /// s0_h, or IDM's s0, m.
    pub min_gap: f64,
    /// T_h, or IDM's T, s.
    pub time_gap: f64,
    /// IDM maximum acceleration, m/s².
    pub a_max: f64,
    /// IDM comfortable deceleration, m/s².
    pub b: f64,
    /// IDM acceleration exponent δ.
    pub delta: f64,
    /// IDM hardest braking, m/s².
    pub b_max: f64,
}

impl Default for HumanConfig {
    fn default() -> Self {
        let p = model::HumanParams::DEFAULT;
        Self {
            rationality: model::HumanModel::DEFAULT_RATIONALITY,
            actions: model::HumanModel::DEFAULT_ACTIONS.into(),
            model: HumanModels::default(),
            weights: FeatureWeights::default(),
            desired_velocity: p.desired_velocity,
            desired_headway: p.desired_headway,
            min_gap: p.min_gap,
            time_gap: p.time_gap,
            a_max: p.a_max,
            b: p.b,
            delta: p.delta,
            b_max: p.b_max,
        }
    }
}

impl From<model::Grid> for ActionGrid {
    fn from(g: model::Grid) -> Self {
        Self {
            min: g.min(),
            max: g.max(),
            count: g.len() as u64,
        }
    }
}

/// The human-model family (`docs/model.md` §3).
///
/// A wire name of a [`model::ModelFamily`]: its names and the OpenAPI enumeration
/// are the model's list ([`model::ModelFamily::NAMES`]), so that a new family needs
/// nothing here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HumanModelName(pub model::ModelFamily);

#[allow(non_upper_case_globals)]
impl HumanModelName {
    /// `features`, for clients that name a family in code.
    pub const Features: Self = Self(model::ModelFamily::Features);
    /// `idm`, for clients that name a family in code.
    pub const Idm: Self = Self(model::ModelFamily::Idm);
}

impl From<model::ModelFamily> for HumanModelName {
    fn from(f: model::ModelFamily) -> Self {
        Self(f)
    }
}

impl From<HumanModelName> for model::ModelFamily {
    fn from(name: HumanModelName) -> Self {
        name.0
    }
}

impl Serialize for HumanModelName {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0.name())
    }
}

impl<'de> Deserialize<'de> for HumanModelName {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = std::borrow::Cow::<'de, str>::deserialize(d)?;
        model::ModelFamily::from_name(&name)
            .map(Self)
            .ok_or_else(|| serde::de::Error::unknown_variant(&name, &model::ModelFamily::NAMES))
    }
}

impl utoipa::PartialSchema for HumanModelName {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{ObjectBuilder, SchemaType, Type};
        ObjectBuilder::new()
            .schema_type(SchemaType::Type(Type::String))
            .description(Some("The human-model family (`docs/model.md` §3)."))
            .enum_values(Some(model::ModelFamily::NAMES))
            .into()
    }
}

impl ToSchema for HumanModelName {}

/// `human.model`: one family's name, or an array of distinct names (`docs/model.md` §3.5).
/// A single name is the same as an array of one; it is echoed as given.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum HumanModels {
    /// A single family, given as a bare name.
    One(HumanModelName),
    /// Distinct families, in the order Φ lists them.
    Several(Vec<HumanModelName>),
}

impl Default for HumanModels {
    fn default() -> Self {
        HumanModels::One(HumanModelName::Features)
    }
}

impl HumanModels {
    /// The listed names, in order.
    pub fn names(&self) -> &[HumanModelName] {
        match self {
            HumanModels::One(name) => std::slice::from_ref(name),
            HumanModels::Several(names) => names,
        }
    }
}

/// Weights of the `features` utility's terms (each ≥ 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct FeatureWeights {
    /// On `(v' − V)²`, per (m/s)².
    pub speed: f64,
    /// On `u²`, per (m/s²)².
    pub accel: f64,
    /// On `(g' − G)²`, per m².
    pub headway: f64,
    /// On `max(0, s0_h + T_h·v' − g')²`, per m².
    pub safety: f64,
    /// On `((s0_h + T_h·v') / max(g', 0.1))²`, dimensionless.
    pub following: f64,
}

impl Default for FeatureWeights {
    /// [`model::FeatureWeights::DEFAULT`], where the calibration is described.
    fn default() -> Self {
        let w = model::FeatureWeights::DEFAULT;
        Self {
            speed: w.speed,
            accel: w.accel,
            headway: w.headway,
            safety: w.safety,
            following: w.following,
        }
    }
}

/// The robot's side of the session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// The robot's action grid U^R, m/s². Default −3…2 in 9 steps of 0.625.
    pub actions: ActionGrid,
    /// Where plans may take the robot; a plan request's `robot_speed` overrides it
    /// for one plan. Default: `min` 0, no `max` (unconstrained).
    pub speed: SpeedBand,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            actions: model::SessionConfig::DEFAULT_ROBOT_ACTIONS.into(),
            speed: SpeedBand::default(),
        }
    }
}

/// A band of robot speeds, m/s (`docs/model.md` §5.4). A plan is infeasible when some step
/// takes the robot's speed above `max` (by more than 10⁻⁹) while raising it, or below `min`
/// while lowering it: a plan may not leave the band nor move further outside it, so a robot
/// that starts outside can always come back.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
#[schema(example = json!({"min": 15.0, "max": 33.0}))]
pub struct SpeedBand {
    /// Lowest speed, m/s (≥ 0).
    pub min: f64,
    /// Highest speed, m/s (≥ `min`); `null` or absent: no upper bound.
    pub max: Option<f64>,
}

impl Default for SpeedBand {
    /// [`model::SpeedBand::UNBOUNDED`]: `min` 0, no `max`.
    fn default() -> Self {
        let band = model::SpeedBand::UNBOUNDED;
        Self {
            min: band.min,
            max: band.max.is_finite().then_some(band.max),
        }
    }
}

/// IDM parameters of every background vehicle (`docs/model.md` §2.4; the paper's values).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct BackgroundConfig {
    /// m/s².
    pub a_max: f64,
    /// m/s².
    pub b: f64,
    /// Desired speed, m/s.
    pub v0: f64,
    /// s.
    pub time_gap: f64,
    /// m.
    pub min_gap: f64,
    /// Acceleration exponent δ (dimensionless).
    pub delta: f64,
    /// m/s².
    pub b_max: f64,
}

impl Default for BackgroundConfig {
    /// [`model::IdmParams::PAPER`].
    fn default() -> Self {
        let p = model::IdmParams::PAPER;
        Self {
            a_max: p.a_max,
            b: p.b,
            v0: p.v0,
            time_gap: p.time_gap,
            min_gap: p.min_gap,
            delta: p.delta,
            b_max: p.b_max,
        }
    }
}

/// The initial belief, how evidence is counted, and what the estimate reports
/// (`docs/model.md` §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct BeliefConfig {
    /// The belief before the first observation.
    pub prior: Prior,
    /// ε ∈ [0, 1): after each update `b ← (1 − ε)·b + ε/|Φ|`. 0 is the paper's exact
    /// recursion; ε > 0 keeps every hypothesis alive and tracks a drifting human.
    pub mixing: f64,
    /// How each observation's evidence is counted: `independent` is the paper's
    /// exact recursion (η = 1); `tempered` (default) weighs each log-likelihood by
    /// η = 1/τ̂, τ̂ the residuals' integrated autocorrelation time (overlapping batch
    /// means of 20), because consecutive actions of one driver are not independent.
    pub evidence: EvidenceCounting,
    /// The credible level of the estimate's `intervals`, in (0, 1).
    #[schema(minimum = 0.5, maximum = 0.999)]
    pub level: f64,
    /// Observations in the model-fit test's window.
    #[schema(minimum = 10, maximum = 10000)]
    pub fit_window: u64,
    /// The model-fit test's p-value below which `estimate.fit.flagged` is true.
    #[schema(exclusive_minimum = 0.0, exclusive_maximum = 1.0)]
    pub fit_alarm: f64,
}

impl Default for BeliefConfig {
    fn default() -> Self {
        Self {
            prior: Prior::Named(PriorName::Uniform),
            mixing: model::SessionConfig::DEFAULT_MIXING,
            evidence: EvidenceCounting::Tempered,
            level: model::interval::DEFAULT_LEVEL,
            fit_window: model::FitSettings::DEFAULT.window as u64,
            fit_alarm: model::FitSettings::DEFAULT.alarm,
        }
    }
}

/// How a belief update counts an observation's evidence (`docs/model.md` §4.6).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum EvidenceCounting {
    /// Weighted by the residuals' effective sample size (the default).
    #[default]
    Tempered,
    /// Every observation fully: the paper's recursion.
    Independent,
}

impl From<EvidenceCounting> for model::EvidenceCounting {
    fn from(e: EvidenceCounting) -> Self {
        match e {
            EvidenceCounting::Tempered => model::EvidenceCounting::Tempered,
            EvidenceCounting::Independent => model::EvidenceCounting::Independent,
        }
    }
}

/// `"uniform"`, or |Φ| non-negative weights in Φ's order (normalised by the server).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum Prior {
    /// A prior by name.
    Named(PriorName),
    /// One weight per hypothesis, in Φ's order (finite, ≥ 0, not all 0), scaled to
    /// sum to 1.
    Weights(Vec<f64>),
}

/// The priors given by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum PriorName {
    /// 1/|Φ| on every hypothesis.
    Uniform,
}
