//! The mathematics of `docs/model.md` §1–4: grids and hypotheses, vehicles and their
//! dynamics, Treiber's IDM, the human model and beliefs. Nothing here knows about HTTP.
//!
//! A model family is one file under `family/` (its wire name, parameters, utility and
//! likelihood fast path, behind the `Family` trait); `family/mod.rs` is the one place
//! that dispatches on [`ModelFamily`], whose variants are listed in `human.rs`. A new
//! family is its file, its variant and its line in `family/mod.rs`
//! (`docs/architecture.md`, "A new human model").

#![warn(missing_docs)]

pub mod action_table;
pub mod belief;
pub mod dynamics;
pub mod evidence;
mod family;
pub mod grid;
pub mod human;
pub mod hypothesis;
pub mod idm;
pub mod interval;
pub mod likelihood;
pub mod predictive;
mod response;
pub mod session;
pub mod speed_band;

pub use action_table::ActionTable;
pub use belief::{entropy, jsd, Belief, BeliefError};
pub use dynamics::{ballistic, transition, transition_into, Role, State, StateError, Vehicle};
pub use evidence::{Evidence, EvidenceCounting, Fit, FitSettings};
pub use grid::{Grid, GridError};
pub use human::{FeatureWeights, HumanModel, HumanParams, ModelFamily, ResponseContext};
pub use hypothesis::{Axis, HypothesisSpace, Param};
pub use idm::IdmParams;
pub use interval::Interval;
pub use likelihood::LikelihoodScratch;
pub use session::{Observation, ObservationOutcome, Session, SessionConfig, SessionError};
pub use speed_band::SpeedBand;
