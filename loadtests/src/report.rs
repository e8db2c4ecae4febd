//! A run's report: printed, and written as JSON and Markdown.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

use serde::Serialize;

use crate::procfs::ProcessSummary;
use crate::robot::{ChecksSummary, FleetPlan};
use crate::stats::EndpointSummary;

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub label: String,
    /// The load generator's command line.
    pub command: String,
    /// Start, s since the Unix epoch.
    pub started_unix_s: u64,
    pub target: String,
    /// "embedded" (server in this process) or "external".
    pub server_mode: &'static str,
    pub users: usize,
    pub ramp_up_s: u64,
    pub run_time_s: u64,
    pub fleet: FleetPlan,
    /// From when every robot had its session to the first final check, s.
    pub steady_window_s: f64,
    /// 1-, 5- and 15-minute load averages at the start and at the end.
    pub load_average_start: Option<[f64; 3]>,
    pub load_average_end: Option<[f64; 3]>,
    /// The share of the machine's CPU time stolen by the host over the steady window.
    pub host_steal_share: Option<f64>,
    pub endpoints: Vec<EndpointSummary>,
    /// Requests with an unexpected status or no answer, over every endpoint.
    pub errors: u64,
    pub checks: ChecksSummary,
    /// No errors and every check passed.
    pub passed: bool,
    /// The server's resident memory and CPU (embedded: this whole process; several
    /// `--server-pid`s: their sum).
    pub server: Option<ProcessSummary>,
    pub load_generator: Option<ProcessSummary>,
    /// goose's own count of requests per name: (succeeded, failed).
    pub goose_requests: BTreeMap<String, (usize, usize)>,
}

impl Report {
    /// The steady-window observation rate, 1/s.
    pub fn observations_per_s(&self) -> f64 {
        self.endpoints
            .iter()
            .find(|e| e.endpoint.contains("observations"))
            .and_then(|e| e.rate_per_s)
            .unwrap_or(0.0)
    }

    pub fn markdown(&self) -> String {
        let mut md = String::new();
        let la =
            |l: Option<[f64; 3]>| l.map_or("?".into(), |[a, b, c]| format!("{a:.2} {b:.2} {c:.2}"));
        let _ = writeln!(md, "# Coax load test `{}`\n", self.label);
        let _ = writeln!(md, "`{}`\n", self.command);
        let _ = writeln!(
            md,
            "- target {} ({} server); {} users, ramp-up {} s, run {} s, {:?} at {} Hz/user, plans {}/s (probe share {}, K={}, hold={}), |Φ|={}",
            self.target,
            self.server_mode,
            self.users,
            self.ramp_up_s,
            self.run_time_s,
            self.fleet.pacing,
            self.fleet.step_hz,
            self.fleet.plans_per_s,
            self.fleet.probe_share,
            self.fleet.plan_horizon,
            self.fleet.plan_hold,
            self.fleet.hypotheses,
        );
        let _ = writeln!(
            md,
            "- steady window {:.1} s; load average {} at start, {} at end; host steal {}",
            self.steady_window_s,
            la(self.load_average_start),
            la(self.load_average_end),
            self.host_steal_share
                .map_or("?".into(), |s| format!("{:.1} %", 100.0 * s))
        );
        let _ = writeln!(
            md,
            "- **{:.0} observations/s**, {} errors, result: **{}**\n",
            self.observations_per_s(),
            self.errors,
            if self.passed { "PASS" } else { "FAIL" }
        );
        md.push_str("| endpoint | requests | req/s (steady) | errors | p50 ms | p95 ms | p99 ms | max ms | statuses |\n");
        md.push_str("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |\n");
        for e in &self.endpoints {
            let statuses: Vec<String> =
                e.statuses.iter().map(|(s, n)| format!("{s}×{n}")).collect();
            let _ = writeln!(
                md,
                "| `{}` | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {} |",
                e.endpoint,
                e.requests,
                e.rate_per_s.map_or("–".into(), |r| format!("{r:.0}")),
                e.errors,
                e.p50_ms,
                e.p95_ms,
                e.p99_ms,
                e.max_ms,
                statuses.join(" ")
            );
        }
        let c = &self.checks;
        let _ = writeln!(
            md,
            "\nChecks: {} sessions created ({} failed), {} checked at the end; {} observations acknowledged with their step, {} wrong acknowledgements, {} read mismatches, **{} lost and {} doubled updates**; {} paced steps started late; {} plans.\n",
            c.sessions_created,
            c.create_failures,
            c.sessions_checked,
            c.observations_acked,
            c.wrong_acks,
            c.read_mismatches,
            c.lost_updates,
            c.doubled_updates,
            c.late_steps,
            c.plans
        );
        if self.fleet.streams {
            let _ = writeln!(
                md,
                "Event streams: {} opened, {} failed; {} observation events read.\n",
                c.streams_opened, c.stream_failures, c.stream_observations
            );
        }
        for (who, p) in [
            ("server", &self.server),
            ("load generator", &self.load_generator),
        ] {
            if let Some(p) = p {
                let pids = p
                    .pids
                    .iter()
                    .map(u32::to_string)
                    .collect::<Vec<_>>()
                    .join(" + ");
                let _ = writeln!(
                    md,
                    "- {who} (pid {pids}): RSS {:.1} MiB at the end of the steady window, {:.1} MiB peak; CPU {:.2} cores over the window",
                    p.rss_end_of_window_mib, p.rss_peak_mib, p.cpu_cores
                );
            }
        }
        md
    }

    /// Writes `DIR/LABEL.json` and `DIR/LABEL.md`.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let json = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        std::fs::write(dir.join(format!("{}.json", self.label)), json + "\n")?;
        std::fs::write(dir.join(format!("{}.md", self.label)), self.markdown())
    }
}
