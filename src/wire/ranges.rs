//! Bounds on request values beyond their types, kept in one place
//! (docs/security.md lists each with the answer past it).
//!
//! [`physical_range`] gives each number of a session config, a state and a plan
//! request the range a real vehicle, driver or objective can have, so that every
//! value derived from them (rollouts, IDM terms, utilities, beliefs) stays finite:
//! an action grid of ±1e308, a parameter grid up to 1e308 or an objective weight of
//! 1e308 is refused with 422 naming the field, rather than answered with `null`s.

use super::FieldError;
use super::ValidationErrors;

/// Longest vehicle id, bytes: ids are echoed in every predicted state of a plan.
pub(crate) const MAX_ID_BYTES: usize = 64;

/// Largest `step`: 2^53, the largest integer every JSON client keeps exactly (a
/// double's mantissa); past it a client's `step + 1` may equal `step`.
pub(crate) const MAX_STEP: u64 = 1 << 53;

/// Largest |`lane`|: more lanes either side of lane 0 than any road has (the widest
/// have about 26), and few enough for a client (the dashboard) to draw each one.
pub(crate) const MAX_LANE: i64 = 100;

/// Records an error under `field` unless `lane` is within ±[`MAX_LANE`].
pub(crate) fn check_lane(field: &str, lane: i64, errors: &mut ValidationErrors) {
    if !(-MAX_LANE..=MAX_LANE).contains(&lane) {
        errors.0.push(FieldError {
            field: field.to_string(),
            message: format!("must be in [-{MAX_LANE}, {MAX_LANE}], got {lane}"),
        });
    }
}

/// Records an error under `field` unless `step` is at most [`MAX_STEP`].
pub(crate) fn check_step(field: &str, step: u64, errors: &mut ValidationErrors) {
    if step > MAX_STEP {
        errors.0.push(FieldError {
            field: field.to_string(),
            message: format!("must be at most 2^53 = {MAX_STEP}, got {step}"),
        });
    }
}

/// Records an error under `field` unless `id` is at most [`MAX_ID_BYTES`] long.
pub(crate) fn check_id(field: &str, id: &str, errors: &mut ValidationErrors) {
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

/// A closed range `[lo, hi]` and its unit, for the message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Range {
    pub lo: f64,
    pub hi: f64,
    pub unit: &'static str,
}

const fn range(lo: f64, hi: f64, unit: &'static str) -> Option<Range> {
    Some(Range { lo, hi, unit })
}

/// The physical range of a human or background-driver parameter called `name` (also
/// the range of a grid estimating it, `parameters[i]`).
pub(crate) fn parameter_range(name: &str) -> Option<Range> {
    match name {
        "desired_velocity" | "v0" => range(0.0, 100.0, "m/s"),
        "desired_headway" => range(0.0, 1000.0, "m"),
        "min_gap" => range(0.0, 100.0, "m"),
        "time_gap" => range(0.0, 10.0, "s"),
        // Kept away from 0: IDM divides by √(a·b).
        "a_max" | "b" => range(0.01, 20.0, "m/s²"),
        "b_max" => range(0.0, 100.0, "m/s²"),
        "delta" => range(0.1, 10.0, ""),
        "rationality" => range(0.0, 100.0, ""),
        _ => None,
    }
}

/// The physical range of the number at `field` (a dotted path, as in the answers),
/// `None` for a field without one (it is then only checked to be finite).
pub(crate) fn physical_range(field: &str) -> Option<Range> {
    let mut segments = field.rsplit('.');
    let last = segments.next().unwrap_or_default();
    let parent = segments.next().unwrap_or_default();
    let grandparent = segments.next().unwrap_or_default();
    if parent.starts_with("vehicles[") {
        return match last {
            "x" => range(-1e6, 1e6, "m"),
            "v" => range(0.0, 100.0, "m/s"),
            "length" => range(0.0, 100.0, "m"),
            _ => None,
        };
    }
    match (grandparent, parent, last) {
        (_, "actions", "min" | "max") => range(-100.0, 100.0, "m/s²"),
        (_, "weights", _) => range(0.0, 1e4, ""),
        (_, "human" | "background", name) => parameter_range(name),
        (_, "", "safety_weight") => range(0.0, 1e6, ""),
        ("objective", _, "weight") => range(0.0, 1e6, ""),
        ("objective", _, "target") => range(-1e6, 1e6, ""),
        _ => None,
    }
}

/// Records an error under `field` when `x` lies outside `range`; whether it is within.
pub(crate) fn check_range(
    field: &str,
    x: f64,
    range: Option<Range>,
    errors: &mut ValidationErrors,
) -> bool {
    let Some(Range { lo, hi, unit }) = range else {
        return true;
    };
    if (lo..=hi).contains(&x) {
        return true;
    }
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    errors.0.push(FieldError {
        field: field.to_string(),
        message: format!("must be in [{lo}, {hi}]{unit}, got {x}"),
    });
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_find_their_ranges() {
        assert_eq!(
            physical_range("state.vehicles[3].v").map(|r| r.hi),
            Some(100.0)
        );
        assert_eq!(
            physical_range("observations[2].state.vehicles[0].x").map(|r| r.lo),
            Some(-1e6)
        );
        assert_eq!(
            physical_range("human.actions.min").map(|r| r.hi),
            Some(100.0)
        );
        assert_eq!(
            physical_range("robot.actions.max").map(|r| r.lo),
            Some(-100.0)
        );
        assert_eq!(
            physical_range("human.rationality").map(|r| r.hi),
            Some(100.0)
        );
        assert_eq!(
            physical_range("human.weights.speed").map(|r| r.hi),
            Some(1e4)
        );
        assert_eq!(physical_range("background.delta").map(|r| r.hi), Some(10.0));
        assert_eq!(
            physical_range("objective.robot_speed.target").map(|r| r.hi),
            Some(1e6)
        );
        assert_eq!(physical_range("safety_weight").map(|r| r.hi), Some(1e6));
        assert_eq!(physical_range("human_action"), None);
        assert_eq!(physical_range("dt"), None);
    }
}
