//! The error answers that several operations share, stated once for the OpenAPI
//! document: each type lists its responses, and an operation's `responses(...)`
//! names the types beside the answers of its own.
//!
//! The variants are never built: a handler answers through
//! [`crate::server::error::ApiError`], whose one match maps each error to its status.

#![allow(dead_code)]

use utoipa::IntoResponses;

use crate::wire::Problem;

/// A JSON request body that cannot be read.
#[derive(IntoResponses)]
pub(crate) enum BodyErrors {
    #[response(
        status = 400,
        description = "The body is not JSON",
        content_type = "application/problem+json"
    )]
    NotJson(Problem),
    #[response(
        status = 413,
        description = "The body is over the size limit",
        content_type = "application/problem+json"
    )]
    TooLarge(Problem),
    #[response(
        status = 415,
        description = "The content type is not JSON",
        content_type = "application/problem+json"
    )]
    NotJsonContent(Problem),
}

/// An id that names no live session of the caller.
#[derive(IntoResponses)]
#[response(
    status = 404,
    description = "No live session has this id",
    content_type = "application/problem+json"
)]
pub(crate) struct NotFound(Problem);

/// The session store cannot be reached.
#[derive(IntoResponses)]
#[response(status = 503, description = "The session store cannot be reached (`Retry-After` says when to retry)", content_type = "application/problem+json",
    headers(("retry-after" = u32, description = "Seconds after which a retry may succeed")))]
pub(crate) struct StoreUnavailable(Problem);

/// No valid API key, when the server has keys.
#[derive(IntoResponses)]
#[response(status = 401, description = "API keys are configured and the request has no valid `Authorization: Bearer` key", content_type = "application/problem+json",
    headers(("www-authenticate" = String, description = "`Bearer`")))]
pub(crate) struct Unauthorized(Problem);

/// The tenant's request rate.
#[derive(IntoResponses)]
#[response(status = 429, description = "The tenant is over its request rate", content_type = "application/problem+json",
    headers(("retry-after" = u64, description = "Seconds to wait before trying again")))]
pub(crate) struct RateLimited(Problem);

/// Anything else.
#[derive(IntoResponses)]
#[response(
    status = 500,
    description = "Internal error",
    content_type = "application/problem+json"
)]
pub(crate) struct Internal(Problem);
