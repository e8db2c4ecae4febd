//! Bounds on request values beyond their types, kept in one place
//! (docs/security.md lists each with the answer past it).

use super::validate::ValidationErrors;
use super::FieldError;

/// Longest vehicle id, bytes: ids are echoed in every predicted state of a plan.
pub const MAX_ID_BYTES: usize = 64;

/// Largest `step`: 2^53, the largest integer every JSON client keeps exactly (a
/// double's mantissa); past it a client's `step + 1` may equal `step`.
pub const MAX_STEP: u64 = 1 << 53;

/// Records an error under `field` unless `step` is at most [`MAX_STEP`].
pub fn check_step(field: &str, step: u64, errors: &mut ValidationErrors) {
    if step > MAX_STEP {
        errors.0.push(FieldError {
            field: field.to_string(),
            message: format!("must be at most 2^53 = {MAX_STEP}, got {step}"),
        });
    }
}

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
