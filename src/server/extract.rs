//! The one JSON extractor: its rejections are problem documents naming the field.

use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{FromRequest, Request};
use axum::http::{header, HeaderMap, StatusCode};
use serde::de::DeserializeOwned;

use super::error::ApiError;
use crate::wire::ValidationErrors;

/// A JSON request body of type `T`.
///
/// Refuses, with [`ApiError`]: a content type other than `application/json` (or a
/// `+json` type) with 415; a body over the size limit with 413; text that is not
/// JSON with 400; JSON that does not fit `T` (wrong type, unknown or missing field,
/// number out of range) with 422 naming the field as a dotted path,
/// e.g. `human.actions.count` or `observations[2].state.vehicles[0].x`.
#[derive(Debug, Clone)]
pub(crate) struct ApiJson<T>(pub T);

impl<T, S> FromRequest<S> for ApiJson<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let JsonBytes(bytes) = JsonBytes::from_request(req, state).await?;
        decode(&bytes).map(Self)
    }
}

/// The raw bytes of a request body whose content type is JSON, for bodies that must
/// look at the JSON before choosing a type; decode them with [`decode`].
#[derive(Debug, Clone)]
pub(crate) struct JsonBytes(pub Bytes);

impl<S> FromRequest<S> for JsonBytes
where
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        if !is_json(req.headers()) {
            return Err(ApiError::UnsupportedMediaType);
        }
        let limit = req
            .extensions()
            .get::<BodyLimit>()
            .map_or(usize::MAX, |l| l.0);
        match Bytes::from_request(req, state).await {
            Ok(bytes) => Ok(Self(bytes)),
            Err(BytesRejection::FailedToBufferBody(e))
                if e.status() == StatusCode::PAYLOAD_TOO_LARGE =>
            {
                Err(ApiError::PayloadTooLarge { limit })
            }
            Err(e) => Err(ApiError::MalformedJson {
                field: None,
                message: e.body_text(),
            }),
        }
    }
}

/// The body size limit in force, in bytes, for error messages.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BodyLimit(pub usize);

fn is_json(headers: &HeaderMap) -> bool {
    let Some(value) = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
    else {
        return false;
    };
    let essence = value.split(';').next().unwrap_or("").trim();
    let Some((kind, subtype)) = essence.split_once('/') else {
        return false;
    };
    let subtype = subtype.to_ascii_lowercase();
    kind.eq_ignore_ascii_case("application") && (subtype == "json" || subtype.ends_with("+json"))
}

/// `bytes` as a `T`, with the error policy of [`ApiJson`].
///
/// Decoded first without tracking the path: the tracking (a string per key) costs
/// about as much as the decoding, and only an error needs it, so a body that fails
/// is decoded a second time, with it ([`decode_naming_field`]).
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    if let Ok(value) = T::deserialize(&mut de) {
        if de.end().is_ok() {
            return Ok(value);
        }
    }
    decode_naming_field(bytes)
}

/// [`decode`]'s answer for a body that fails: the error names the offending field.
pub(crate) fn decode_naming_field<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        // A body that does not fit `T` may also not be JSON at all further on
        // (`{} trailing`, a truncated object): not being JSON takes precedence.
        // The check parses a full `Value`, not `IgnoredAny`: only that validates the
        // strings it skips (UTF-8, lone surrogates) and bounds the nesting depth
        // (serde_json's recursion limit, 128), so that a body nested 10 000 deep is
        // 400 whatever type it was decoded as.
        if e.inner().classify() == serde_json::error::Category::Data {
            if let Err(syntax) = serde_json::from_slice::<serde_json::Value>(bytes) {
                if !is_out_of_range(&syntax) {
                    return json_error(None, syntax);
                }
            }
        }
        let field = field_name(&e.path().to_string(), e.inner());
        json_error(field, e.into_inner())
    })?;
    de.end().map_err(|e| json_error(None, e))?;
    Ok(value)
}

fn json_error(field: Option<String>, e: serde_json::Error) -> ApiError {
    use serde_json::error::Category;
    let out_of_range = is_out_of_range(&e);
    let message = without_position(&e);
    match e.classify() {
        Category::Syntax | Category::Eof | Category::Io if !out_of_range => {
            ApiError::MalformedJson { field, message }
        }
        Category::Syntax | Category::Eof | Category::Io | Category::Data => {
            let field = field.unwrap_or_default();
            ApiError::Invalid(ValidationErrors::single(field, message))
        }
    }
}

/// serde_json counts an unrepresentable number (`1e999`) as a syntax error, but the
/// text is well-formed JSON: its value is what is wrong.
fn is_out_of_range(e: &serde_json::Error) -> bool {
    e.to_string().starts_with("number out of range")
}

/// serde_json's message without its " at line 1 column 7" suffix.
fn without_position(e: &serde_json::Error) -> String {
    let text = e.to_string();
    match text.rfind(" at line ") {
        Some(at) if e.line() > 0 => text[..at].to_string(),
        _ => text,
    }
}

/// The dotted path of the offending field: serde_path_to_error's path, extended by
/// the name in a "missing field `x`" message (the path stops at the parent).
fn field_name(path: &str, e: &serde_json::Error) -> Option<String> {
    let path = if path == "." { "" } else { path };
    let text = e.to_string();
    let missing = text
        .strip_prefix("missing field `")
        .and_then(|rest| rest.split('`').next());
    match (path, missing) {
        ("", None) => None,
        ("", Some(name)) => Some(name.to_string()),
        (path, Some(name)) => Some(format!("{path}.{name}")),
        (path, None) => Some(path.to_string()),
    }
}
