//! `--api-key` / `COAX_API_KEY` against a server that wants one: without the key the
//! fleet does not start (a 401 that says what to pass), with it every check passes,
//! and the report never holds the key.

use std::process::Command;

use coax::server::EmbeddedServer;

const KEY: &str = "fleet-test-key";

#[test]
fn a_fleet_against_a_keyed_server_needs_the_key_and_passes_with_it() {
    let dir = std::env::temp_dir().join(format!("coax-loadtests-keyed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let keys = dir.join("keys.txt");
    std::fs::write(&keys, format!("fleet:{KEY}\n")).unwrap();
    let server = EmbeddedServer::start_with(&["--api-keys", keys.to_str().unwrap()])
        .expect("the keyed server starts");
    let url = server.url();
    let fleet = |key: Option<&str>| {
        let mut command = Command::new(env!("CARGO_BIN_EXE_coax-loadtests"));
        command.env_remove("COAX_API_KEY").args([
            "--host",
            &url,
            "--users",
            "2",
            "--ramp-up",
            "1",
            "--run-time",
            "1",
            "--label",
            "keyed",
            "--report",
            dir.to_str().unwrap(),
        ]);
        if let Some(key) = key {
            command.env("COAX_API_KEY", key);
        }
        let out = command.output().expect("the load generator runs");
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        (out.status.success(), text)
    };

    let (ok, text) = fleet(None);
    assert!(!ok, "ran without a key:\n{text}");
    assert!(
        text.contains("401") && text.contains("--api-key") && text.contains("COAX_API_KEY"),
        "{text}"
    );
    let (ok, text) = fleet(Some("wrong"));
    assert!(!ok && text.contains("was refused"), "{text}");

    let (ok, text) = fleet(Some(KEY));
    assert!(ok, "{text}");
    let report = std::fs::read_to_string(dir.join("keyed.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&report).unwrap();
    assert_eq!(v["passed"], true);
    assert_eq!(v["checks"]["sessions_created"], 2);
    assert!(!report.contains(KEY), "the report holds the key");
    let _ = std::fs::remove_dir_all(&dir);
}
