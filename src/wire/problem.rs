use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// An RFC 9457 problem document (`application/problem+json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({
    "type": "urn:coax:problem:step-conflict",
    "title": "Step conflict",
    "status": 409,
    "detail": "step 0 was already applied with a different body",
    "errors": [
        {
            "field": "step",
            "message": "step 0 was already applied with a different body"
        }
    ]
}))]
pub struct Problem {
    /// A URI naming the problem class.
    #[serde(rename = "type")]
    pub kind: String,
    /// A short summary of the problem class, the same for every occurrence.
    pub title: String,
    /// The HTTP status code.
    pub status: u16,
    /// What went wrong with this request.
    pub detail: String,
    /// For validation problems: each offending field and what is wrong with it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldError>,
}

/// One invalid field: a dotted path into the request body (`human.actions.count`,
/// `observations[3].state.vehicles`) and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct FieldError {
    /// The dotted path of the field (`header:NAME` for a request header).
    pub field: String,
    /// What is wrong with its value.
    pub message: String,
}
