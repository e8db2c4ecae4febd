//! [`SetupError`]: why a server cannot start. Each message is what the operator
//! reads in the log line `cannot start`.

use super::access::KeysFileError;
use super::store::OpenError;
use crate::planner::PlannerBuildError;

/// Why [`Application::build`](super::Application::build) cannot start a server.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The API keys file cannot be read or is invalid.
    #[error(transparent)]
    Keys(#[from] KeysFileError),
    /// The session store cannot be opened, or would lose sessions.
    #[error(transparent)]
    Store(#[from] OpenError),
    /// The planner's thread pool does not start.
    #[error(transparent)]
    Planner(#[from] PlannerBuildError),
    /// The listening socket cannot be bound.
    #[error(transparent)]
    Bind(#[from] std::io::Error),
}
