//! [`Tenant`]: who a request acts for and who owns a session.

use std::fmt;
use std::sync::Arc;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The tenant a request acts for; sessions belong to the tenant that created them.
///
/// A server without API keys has one tenant, [`Tenant::open`]; a keys file names
/// the others, never with the empty name, so the two cannot meet. Serialised as
/// its name (the open tenant as `""`).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Tenant(Arc<str>);

impl Tenant {
    /// The one tenant of a server without keys.
    pub fn open() -> Self {
        Self(Arc::from(""))
    }

    /// The tenant called `name` (a keys file's name; never empty there).
    pub fn new(name: &str) -> Self {
        Self(Arc::from(name))
    }

    /// Its name; `""` for the open tenant.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

/// The open tenant: what a record stored before tenants existed belongs to.
impl Default for Tenant {
    fn default() -> Self {
        Self::open()
    }
}

impl fmt::Display for Tenant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl Serialize for Tenant {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.0)
    }
}

impl<'de> Deserialize<'de> for Tenant {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let name = String::deserialize(deserializer)?;
        Ok(Self(Arc::from(name)))
    }
}
