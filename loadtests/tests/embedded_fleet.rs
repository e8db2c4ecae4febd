//! The load generator end to end: a small fleet against its embedded server.

use std::process::Command;

#[test]
fn a_small_fleet_against_the_embedded_server_passes_every_check_and_writes_its_report() {
    let dir = std::env::temp_dir().join(format!("coax-loadtests-{}", std::process::id()));
    let output = Command::new(env!("CARGO_BIN_EXE_coax-loadtests"))
        .args([
            "--embedded",
            "--users",
            "5",
            "--ramp-up",
            "1",
            "--run-time",
            "2",
        ])
        .args(["--read-every", "5", "--label", "embedded-smoke", "--report"])
        .arg(&dir)
        .output()
        .expect("the load generator runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("embedded-smoke.json")).unwrap()).unwrap();
    assert_eq!(report["passed"], true);
    assert_eq!(report["errors"], 0);
    let checks = &report["checks"];
    assert_eq!(checks["sessions_created"], 5);
    assert_eq!(checks["sessions_checked"], 5);
    assert_eq!(checks["lost_updates"], 0);
    assert!(checks["observations_acked"].as_u64().unwrap() >= 5 * 10);
    assert!(dir.join("embedded-smoke.md").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
