//! [`Checker`]: the checks of one value each, shared by `validate` and
//! `validate_plan`, each recording its error under the field's dotted path.

use super::ranges;
use super::ValidationErrors;
use crate::model::Grid;

/// Checks for one value; each records an error under `field` and returns whether
/// the value passed, so that dependent checks can be skipped.
pub(super) struct Checker<'a> {
    pub(super) errors: &'a mut ValidationErrors,
}

impl Checker<'_> {
    /// Finite and within the field's physical range ([`ranges::physical_range`]).
    pub(super) fn finite(&mut self, field: &str, x: f64) -> bool {
        if x.is_finite() {
            ranges::check_range(field, x, ranges::physical_range(field), self.errors)
        } else {
            self.errors.push(field, "must be a finite number");
            false
        }
    }

    /// [`Checker::finite`] and > 0.
    pub(super) fn positive(&mut self, field: &str, x: f64) -> bool {
        if !self.finite(field, x) {
            return false;
        }
        if x > 0.0 {
            true
        } else {
            self.errors.push(field, format!("must be > 0, got {x}"));
            false
        }
    }

    /// [`Checker::finite`] and ≥ 0.
    pub(super) fn non_negative(&mut self, field: &str, x: f64) -> bool {
        if !self.finite(field, x) {
            return false;
        }
        if x >= 0.0 {
            true
        } else {
            self.errors.push(field, format!("must be ≥ 0, got {x}"));
            false
        }
    }

    /// A plan's weight: finite, then ≥ 0, then within its physical range (the sign
    /// is named before the range, unlike [`Checker::non_negative`]).
    pub(super) fn weight(&mut self, field: &str, x: f64) -> bool {
        if !x.is_finite() {
            self.errors.push(field, "must be a finite number");
            return false;
        }
        if x < 0.0 {
            self.errors.push(field, format!("must be ≥ 0, got {x}"));
            return false;
        }
        ranges::check_range(field, x, ranges::physical_range(field), self.errors)
    }

    /// A count in `1..=max`.
    pub(super) fn count(&mut self, field: &str, n: u64, max: usize) -> bool {
        if (1..=max as u64).contains(&n) {
            true
        } else {
            self.errors
                .push(field, format!("must be in 1..={max}, got {n}"));
            false
        }
    }

    /// A grid with `count` in `1..=max_count`.
    pub(super) fn grid(
        &mut self,
        field: &str,
        min: f64,
        max: f64,
        count: u64,
        max_count: usize,
    ) -> Option<Grid> {
        let ok_min = self.finite(&format!("{field}.min"), min);
        let ok_max = self.finite(&format!("{field}.max"), max);
        if count == 0 {
            self.errors
                .push(format!("{field}.count"), "must be at least 1");
            return None;
        }
        if count > max_count as u64 {
            self.errors.push(
                format!("{field}.count"),
                format!("must be at most {max_count} (the server's limit), got {count}"),
            );
            return None;
        }
        if !(ok_min && ok_max) {
            return None;
        }
        match Grid::new(min, max, count as usize) {
            Ok(g) => Some(g),
            Err(e) => {
                self.errors.push(field, e.to_string());
                None
            }
        }
    }
}
