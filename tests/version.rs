//! One version string: the server's (`Cargo.toml`) is the OpenAPI document's
//! `info.version`, the Rust client's and the Python package's (`__version__` in
//! `clients/python/src/coax_client/__init__.py`, which `pyproject.toml` takes as
//! the distribution's version).

use std::fs;
use std::path::Path;

const SERVER: &str = env!("CARGO_PKG_VERSION");

fn read(path: &str) -> String {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()))
}

/// The quoted value of the first line `key = "value"` (`key` as written) after the
/// line `section` (`None`: from the top).
fn assigned(text: &str, section: Option<&str>, key: &str) -> Option<String> {
    let mut lines = text.lines();
    if let Some(section) = section {
        lines.find(|l| l.trim() == section)?;
    }
    lines.find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == key).then(|| v.trim().trim_matches('"').to_string())
    })
}

#[test]
fn the_openapi_document_has_the_servers_version() {
    let document: serde_json::Value = serde_json::from_str(&read("openapi/openapi.json")).unwrap();
    assert_eq!(document["info"]["version"], SERVER);
}

#[test]
fn the_rust_client_has_the_servers_version() {
    let manifest = read("clients/rust/coax-client/Cargo.toml");
    assert_eq!(
        assigned(&manifest, Some("[package]"), "version").as_deref(),
        Some(SERVER)
    );
}

#[test]
fn the_python_package_has_the_servers_version() {
    let pyproject = read("clients/python/pyproject.toml");
    // The distribution takes its version from the package (one string in Python too).
    assert_eq!(
        assigned(&pyproject, Some("[project]"), "dynamic").as_deref(),
        Some("[\"version\"]")
    );
    assert_eq!(
        assigned(&pyproject, Some("[tool.hatch.version]"), "path").as_deref(),
        Some("src/coax_client/__init__.py")
    );
    let package = read("clients/python/src/coax_client/__init__.py");
    assert_eq!(
        assigned(&package, None, "__version__").as_deref(),
        Some(SERVER)
    );
}
