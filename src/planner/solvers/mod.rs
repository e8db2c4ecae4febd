//! Everything about solvers: the name a request gives ([`Solver`], `name.rs`), the
//! seam a solver implements (`search.rs`), the solvers, one file each, and the one
//! list of them ([`ALL`]). A new solver is its file (a type implementing [`Search`]
//! and [`Listed`], carrying its own settings and buffers) and, here, its `mod` line
//! and its entry in the list. Everything that maps names to solvers reads the list:
//! [`names`], [`by_name`], a planner's [`Solvers`] and the wire form of [`Solver`]
//! (serde and the OpenAPI enumeration), which lives here rather than beside the
//! type because `name.rs` must stay a leaf below the solvers (they read the request
//! types, which name it).

mod dp;
mod exhaustive;
pub(super) mod name;
mod search;

use std::fmt;
use std::sync::LazyLock;

use serde::de::{self, EnumAccess, VariantAccess, Visitor};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use self::dp::Dp;
use self::exhaustive::Exhaustive;
pub use self::name::Solver;
pub use self::search::{Listed, Search};
use crate::planner::config::PlannerConfig;

/// A solver of the list: its wire name and how a planner makes it.
pub struct Entry {
    /// [`Listed::NAME`].
    pub name: &'static str,
    make: fn(&PlannerConfig) -> Box<dyn Search>,
}

impl Entry {
    /// The entry of `S`.
    const fn of<S: Listed>() -> Self {
        Self {
            name: S::NAME,
            make: make::<S>,
        }
    }
}

fn make<S: Listed>(config: &PlannerConfig) -> Box<dyn Search> {
    Box::new(S::new(config))
}

/// Every solver, in the wire's order (the OpenAPI enumeration's). Names are distinct.
pub static ALL: &[Entry] = &[Entry::of::<Dp>(), Entry::of::<Exhaustive>()];

/// The wire names of [`ALL`], in its order.
pub fn names() -> &'static [&'static str] {
    // Built once: serde's `unknown_variant` wants a `'static` slice.
    static NAMES: LazyLock<Vec<&'static str>> =
        LazyLock::new(|| ALL.iter().map(|s| s.name).collect());
    &NAMES
}

/// The listed solver of wire name `name`, if there is one.
pub fn by_name(name: &str) -> Option<Solver> {
    ALL.iter()
        .find(|s| s.name == name)
        .map(|s| Solver::listed(s.name))
}

// Test only: the solvers resolved on this thread, so that a test can count a plan's.
#[cfg(test)]
thread_local! {
    pub(in crate::planner) static RESOLVED: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// A planner's solvers, one of each of [`ALL`] in its order, made with the planner's
/// settings.
pub struct Solvers(Vec<Box<dyn Search>>);

impl Solvers {
    /// Every listed solver, made from `config`.
    pub fn new(config: &PlannerConfig) -> Self {
        Self(ALL.iter().map(|s| (s.make)(config)).collect())
    }

    /// The solver `solver` names.
    pub fn get(&self, solver: Solver) -> &dyn Search {
        #[cfg(test)]
        RESOLVED.with(|n| n.set(n.get() + 1));
        let at = ALL
            .iter()
            .position(|s| s.name == solver.name())
            .expect("a Solver names a listed solver (by_name, or a constant the tests check)");
        &*self.0[at]
    }
}

impl fmt::Debug for Solvers {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(names()).finish()
    }
}

impl Serialize for Solver {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Solver {
    /// As a derived enum of unit variants would, so that a bad `solver` gets the
    /// answers of any other enum field of the API: through `deserialize_enum`
    /// (serde_json refuses a value that is neither a string nor a one-key object as
    /// malformed JSON, and takes `{"dp": null}`), a name not listed failing as an
    /// unknown variant.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_enum("Solver", names(), SolverVisitor)
    }
}

/// [`Solver`]'s enum: a variant, which is a listed name, and no content.
struct SolverVisitor;

impl<'de> Visitor<'de> for SolverVisitor {
    type Value = Solver;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("enum Solver")
    }

    fn visit_enum<A: EnumAccess<'de>>(self, data: A) -> Result<Solver, A::Error> {
        let (Variant(solver), content) = data.variant()?;
        content.unit_variant()?;
        Ok(solver)
    }
}

/// A variant's identifier: a listed name.
struct Variant(Solver);

impl<'de> Deserialize<'de> for Variant {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_identifier(VariantVisitor)
    }
}

struct VariantVisitor;

impl Visitor<'_> for VariantVisitor {
    type Value = Variant;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("variant identifier")
    }

    fn visit_str<E: de::Error>(self, name: &str) -> Result<Variant, E> {
        by_name(name)
            .map(Variant)
            .ok_or_else(|| E::unknown_variant(name, names()))
    }
}

impl utoipa::PartialSchema for Solver {
    /// A string enumeration of [`names`], in [`ALL`]'s order.
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{ObjectBuilder, SchemaType, Type};
        ObjectBuilder::new()
            .schema_type(SchemaType::Type(Type::String))
            .description(Some(
                "The search a plan request names (`solver`, default `dp`).",
            ))
            .enum_values(Some(names().iter().copied()))
            .into()
    }
}

impl ToSchema for Solver {}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;

    #[test]
    fn every_solver_has_a_distinct_name_that_round_trips_through_the_wire() {
        let distinct: BTreeSet<&str> = names().iter().copied().collect();
        assert_eq!(distinct.len(), ALL.len(), "names {:?}", names());
        let solvers = Solvers::new(&PlannerConfig::default());
        for entry in ALL {
            let name = entry.name;
            let solver = by_name(name).expect(name);
            assert_eq!(solver.name(), name);
            solvers.get(solver);
            let json = serde_json::to_value(solver).unwrap();
            assert_eq!(json, serde_json::Value::from(name));
            assert_eq!(serde_json::from_value::<Solver>(json).unwrap(), solver);
        }
    }

    #[test]
    fn the_constants_and_the_default_name_listed_solvers() {
        let solvers = Solvers::new(&PlannerConfig::default());
        for (solver, name) in [(Solver::Dp, "dp"), (Solver::Exhaustive, "exhaustive")] {
            assert_eq!(by_name(solver.name()), Some(solver));
            assert_eq!(solver.name(), name);
            solvers.get(solver);
        }
        assert_eq!(Solver::default(), Solver::Dp);
    }

    #[test]
    fn a_name_not_listed_or_not_a_name_fails_as_for_a_derived_enum() {
        assert_eq!(by_name("Dp"), None);
        let error = |json: &str| {
            serde_json::from_str::<Solver>(json)
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            error(r#""greedy""#),
            "unknown variant `greedy`, expected `dp` or `exhaustive` at line 1 column 8"
        );
        assert_eq!(error("5"), "expected value at line 1 column 1");
        assert_eq!(
            error(r#"{"dp": 1}"#),
            "invalid type: integer `1`, expected unit at line 1 column 8"
        );
        let unit = serde_json::from_str::<Solver>(r#"{"exhaustive": null}"#).unwrap();
        assert_eq!(unit, Solver::Exhaustive);
    }
}
