//! Bounds on request values beyond their types, kept in one place
//! (docs/security.md lists each with the answer past it).

use super::validate::ValidationErrors;
use super::FieldError;

/// Longest vehicle id, bytes: ids are echoed in every predicted state of a plan.
pub const MAX_ID_BYTES: usize = 64;

/// Records an error under `field` unless `id` is at most [`MAX_ID_BYTES`] long.
pub fn check_id(field: &str, id: &str, errors: &mut ValidationErrors) {
    if id.len() > MAX_ID_BYTES {
        errors.0.push(FieldError {
            field: field.to_string(),
            message: format!(
                "must be at most {MAX_ID_BYTES} bytes long, got {}",
                id.len()
            ),
        });
    }
}
