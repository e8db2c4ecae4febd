//! The command line as documented: every `--set` example in the READMEs, docs/paper.md,
//! docs/study.md and the help texts works, the summary's truth follows the simulated
//! human, and unknown names are errors listing the known ones.

use std::path::Path;
use std::process::Command;

use coax_sim::paper::PaperConfig;
use coax_sim::scenario::ScenarioConfig;
use coax_sim::study::session::{self, Model};
use coax_sim::study::{policy, Scenario};

fn docs() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    [
        "README.md",
        "../../../README.md",
        "../../../docs/paper.md",
        "../../../docs/study.md",
        "src/main.rs",
    ]
    .iter()
    .map(|f| {
        let text = std::fs::read_to_string(root.join(f)).expect("the doc exists");
        (f.to_string(), text)
    })
    .collect()
}

/// Every `--set KEY=VALUE` in the docs (placeholders like `key.path=value` or
/// `KEY=VALUE` skipped).
fn documented_sets() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (file, text) in docs() {
        let tokens: Vec<&str> = text
            .split(|c: char| c.is_whitespace() || c == '`' || c == '[' || c == ']')
            .filter(|t| !t.is_empty())
            .collect();
        for w in tokens.windows(2) {
            let placeholder = w[1].starts_with("key.path") || w[1].starts_with("KEY=");
            if w[0] == "--set" && w[1].contains('=') && !placeholder {
                let set = w[1].trim_end_matches([')', ',', '.', ';']).to_string();
                out.push((file.clone(), set));
            }
        }
    }
    out
}

#[test]
fn every_documented_set_example_applies() {
    let sets = documented_sets();
    assert!(sets.len() >= 4, "too few examples found: {sets:?}");
    for (file, set) in sets {
        let first = set.split('.').next().unwrap_or("");
        let set = std::slice::from_ref(&set);
        let result = if PaperConfig::NAMES.contains(&first) {
            PaperConfig::load(None, set)
                .map(|_| ())
                .map_err(|e| e.to_string())
        } else {
            // A world's `--set` (`config`, `world`) or a study's (a field of every
            // run's session config): whichever takes it.
            let band = policy::band(Scenario::Velocity);
            let (config, _) = session::session_config(Scenario::Velocity, &[Model::Idm], band, &[])
                .expect("the study's session");
            ScenarioConfig::scenario1()
                .with_overrides(set)
                .map(|_| ())
                .map_err(|e| e.to_string())
                .or_else(|world| {
                    session::with_overrides(config, set)
                        .map(|_| ())
                        .map_err(|study| format!("{world}; as a study's: {study}"))
                })
        };
        assert!(result.is_ok(), "{file}: --set {set:?}: {:?}", result.err());
    }
}

#[test]
fn the_truth_follows_the_simulated_human() {
    let c = PaperConfig::load(None, &["velocity.world.human.v0=28".to_string()]).unwrap();
    assert_eq!(c.velocity.truth(), 28.0);
    let c = PaperConfig::load(None, &["headway.world.human.time_gap=2".to_string()]).unwrap();
    assert_eq!(c.headway.truth(), 2.0);
    // The paper variant's desired headway is s0 + T·v at the cruise speed.
    let c = PaperConfig::load(None, &["headway_paper.world.human.time_gap=2".to_string()]).unwrap();
    assert_eq!(c.headway_paper.truth(), 2.0 + 2.0 * 20.0);
    // The old key is still refused, naming itself.
    let err = PaperConfig::load(None, &["velocity.world.human.idm.v0=28".to_string()]).unwrap_err();
    assert!(
        err.to_string().contains("velocity.world.human.idm"),
        "{err}"
    );
}

fn coax_sim(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_coax-sim"))
        .args(args)
        .output()
        .expect("coax-sim runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn an_unknown_only_is_an_error_listing_the_known_experiments() {
    let dir = std::env::temp_dir().join(format!("coax-sim-only-{}", std::process::id()));
    let (ok, _, err) = coax_sim(&[
        "paper",
        "--only",
        "velosity",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!ok, "exit 0");
    assert!(
        err.contains("velosity") && err.contains("velocity, headway, headway_paper"),
        "{err}"
    );
    assert!(!dir.exists(), "it ran something");
}

#[test]
fn an_equal_start_only_says_it_comes_with_its_parent() {
    let dir = std::env::temp_dir().join(format!("coax-sim-only-eq-{}", std::process::id()));
    let (ok, _, err) = coax_sim(&[
        "paper",
        "--only",
        "headway_equal_start",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!ok, "exit 0");
    assert!(
        err.contains("headway_equal_start")
            && err.contains("use --only headway ")
            && err.contains("velocity, headway, headway_paper"),
        "{err}"
    );
    assert!(!dir.exists(), "it ran something");
    // A name that only looks like one is unknown.
    let err = PaperConfig::check_only(&["velosity_equal_start".to_string()]).unwrap_err();
    assert!(err.contains("no such experiment"), "{err}");
}

#[test]
fn paper_config_round_trips_with_the_equal_start_variant() {
    let (ok, out, err) = coax_sim(&["paper-config"]);
    assert!(ok, "{err}");
    let file = std::env::temp_dir().join(format!("coax-sim-config-{}.json", std::process::id()));
    std::fs::write(&file, &out).unwrap();
    let loaded = PaperConfig::load(Some(&file), &[]);
    let _ = std::fs::remove_file(&file);
    let loaded = loaded.expect("paper-config's output loads");
    assert_eq!(loaded, PaperConfig::default());
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["headway"]["equal_start"]["decide_at_s"], 30.0);
    assert!(v["velocity"]["equal_start"].is_null());
    // It can be switched off, moved, and switched on for another experiment.
    let c = PaperConfig::load(
        None,
        &[
            "headway.equal_start=null".to_string(),
            "headway_paper.equal_start.decide_at_s=40".to_string(),
            r#"velocity.equal_start={"decide_at_s": 30}"#.to_string(),
        ],
    )
    .unwrap();
    assert!(c.headway.equal_start.is_none());
    assert_eq!(c.headway_paper.equal_start.unwrap().decide_at_s, 40.0);
    assert_eq!(c.velocity.equal_start.unwrap().decide_at_s, 30.0);
}

#[test]
fn the_documented_paper_config_example_prints_the_changed_human() {
    let (ok, out, err) = coax_sim(&["paper-config", "--set", "velocity.world.human.v0=28"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["velocity"]["world"]["human"]["v0"], 28.0);
    assert!(
        v["velocity"].get("truth").is_none(),
        "the truth is derived, not set"
    );
}

/// `coax-sim study ARGS --out /nonexistent/x`, which must be refused: its stderr.
fn study_refusal(args: &[&str]) -> String {
    let mut argv = vec!["study"];
    argv.extend_from_slice(args);
    argv.extend_from_slice(&["--out", "/nonexistent/x"]);
    let (ok, _, err) = coax_sim(&argv);
    assert!(!ok, "{argv:?} was accepted: {err}");
    err
}

#[test]
fn study_refuses_unknown_names() {
    let err = study_refusal(&["--scenario", "velocity", "--policies", "active,pasive"]);
    assert!(
        err.contains("\"pasive\"") && err.contains("passive-early"),
        "{err}"
    );
    let err = study_refusal(&["--scenario", "velosity"]);
    assert!(err.contains("velocity, headway"), "{err}");
    let err = study_refusal(&["--scenario", "velocity", "--models", "features,idn"]);
    assert!(err.contains("known: features, idm"), "{err}");
    let err = study_refusal(&["--scenario", "velocity", "--decisions", "point,beleif"]);
    assert!(
        err.contains("\"beleif\"") && err.contains("known: point, belief"),
        "{err}"
    );
}

#[test]
fn paper_config_and_config_explain_their_set_flag() {
    for command in [&["paper-config", "--help"][..], &["config", "--help"][..]] {
        let (ok, out, err) = coax_sim(command);
        assert!(ok, "{err}");
        let after = out.split("--set <KEY=VALUE>").nth(1).unwrap_or("");
        assert!(
            after.trim_start().starts_with("Override a field"),
            "{command:?}: --set has no help:\n{out}"
        );
    }
}

#[test]
fn paper_against_a_server_prints_each_sessions_dashboard_link() {
    let server = coax::server::EmbeddedServer::start().expect("a server");
    let url = server.url();
    let dir = std::env::temp_dir().join(format!("coax-sim-links-{}", std::process::id()));
    let (ok, _, err) = coax_sim(&[
        "paper",
        "--server",
        &url,
        "--only",
        "velocity",
        "--set",
        "velocity.world.duration=3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(ok, "{err}");
    let links: Vec<&str> = err
        .lines()
        .filter(|l| l.contains(&format!("{url}/ui/#/sessions/")))
        .collect();
    assert_eq!(links.len(), 2, "one per approach:\n{err}");
    assert!(links.iter().any(|l| l.contains("velocity active")), "{err}");
    assert!(
        links.iter().any(|l| l.contains("velocity passive")),
        "{err}"
    );
}
