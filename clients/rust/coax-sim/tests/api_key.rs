//! `--api-key` / `COAX_API_KEY` against a server that wants one: `paper --server`
//! and `study --server` run with the key, and without it (or with a wrong one) stop
//! at once with a message that says what to do.

use std::process::Command;

use coax::server::EmbeddedServer;

const KEY: &str = "sim-test-key";

fn keyed_server() -> EmbeddedServer {
    let file = std::env::temp_dir().join(format!("coax-sim-keys-{}.txt", std::process::id()));
    std::fs::write(&file, format!("sim:{KEY}\n")).unwrap();
    EmbeddedServer::start_with(&["--api-keys", file.to_str().unwrap()])
        .expect("the keyed server starts")
}

/// `coax-sim ARGS` with `COAX_API_KEY` set to `env_key` (or unset).
fn coax_sim(args: &[&str], env_key: Option<&str>) -> (bool, String) {
    let mut command = Command::new(env!("CARGO_BIN_EXE_coax-sim"));
    command.args(args).env_remove("COAX_API_KEY");
    if let Some(key) = env_key {
        command.env("COAX_API_KEY", key);
    }
    let out = command.output().expect("coax-sim runs");
    (
        out.status.success(),
        format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
    )
}

#[test]
fn paper_and_study_against_a_keyed_server_need_the_key_and_run_with_it() {
    let server = keyed_server();
    let url = server.url();
    let dir = std::env::temp_dir().join(format!("coax-sim-keyed-{}", std::process::id()));
    let out = dir.to_str().unwrap();
    let paper = [
        "paper",
        "--server",
        &url,
        "--only",
        "velocity",
        "--set",
        "velocity.world.duration=2",
        "--out",
        out,
    ];

    let (ok, text) = coax_sim(&paper, None);
    assert!(!ok, "ran without a key:\n{text}");
    assert!(
        text.contains("401") && text.contains("--api-key") && text.contains("COAX_API_KEY"),
        "{text}"
    );
    assert!(!dir.join("summary.json").exists(), "it ran something");

    let with_wrong = [&paper[..], &["--api-key", "not-the-key"]].concat();
    let (ok, text) = coax_sim(&with_wrong, None);
    assert!(
        !ok && text.contains("401") && text.contains("was refused"),
        "{text}"
    );
    assert!(!text.contains("not-the-key"), "the key is echoed: {text}");

    let with_key = [&paper[..], &["--api-key", KEY]].concat();
    let (ok, text) = coax_sim(&with_key, None);
    assert!(ok, "{text}");
    assert!(dir.join("summary.json").is_file());

    // The study, keyed through the environment.
    let study = [
        "study",
        "--scenario",
        "velocity",
        "--humans",
        "1",
        "--policies",
        "passive",
        "--server",
        &url,
        "--out",
        out,
    ];
    let (ok, text) = coax_sim(&study, None);
    assert!(
        !ok && text.contains("401") && text.contains("COAX_API_KEY"),
        "{text}"
    );
    let (ok, text) = coax_sim(&study, Some(KEY));
    assert!(ok, "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_help_never_shows_the_keys_value() {
    let (ok, text) = coax_sim(&["paper", "--help"], Some("very-secret"));
    assert!(ok, "{text}");
    assert!(
        text.contains("--api-key") && text.contains("COAX_API_KEY"),
        "{text}"
    );
    assert!(!text.contains("very-secret"), "{text}");
}
