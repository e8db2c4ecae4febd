//! [`Kind`]: the kinds of event a session publishes.

/// The kinds of event a session publishes (`lagged` is a reader's own).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Observation,
    Plan,
    End,
}

impl Kind {
    /// The SSE `event:` name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Observation => "observation",
            Self::Plan => "plan",
            Self::End => "end",
        }
    }

    pub fn parse(name: &str) -> Option<Self> {
        [Self::Observation, Self::Plan, Self::End]
            .into_iter()
            .find(|k| k.name() == name)
    }
}
