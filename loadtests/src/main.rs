//! `coax-loadtests`: a fleet of simulated robots against a Coax server, one goose
//! user per robot (see `loadtests/README.md`).

mod procfs;
mod report;
mod robot;
mod stats;
mod world;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, SystemTime};

use clap::Parser;
use coax::server::EmbeddedServer;
use goose::config::GooseConfiguration;
use goose::GooseAttack;
use gumdrop::Options;

use report::Report;
use robot::{Fleet, FleetPlan, Pacing};

/// A fleet of simulated robots, each with its own Coax session and IDM world.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// The server's base URL.
    #[arg(
        long,
        default_value = "http://127.0.0.1:8080",
        conflicts_with = "embedded"
    )]
    host: String,
    /// API key for a server started with `--api-keys` (sent as `Authorization:
    /// Bearer`; default: `$COAX_API_KEY`). Every robot uses it, so the fleet is one
    /// tenant.
    #[arg(long, env = "COAX_API_KEY", hide_env_values = true)]
    api_key: Option<String>,
    /// Start a Coax server in this process on a free loopback port and test it
    /// (convenient; for honest numbers run the release `coax` as its own process).
    #[arg(long)]
    embedded: bool,
    /// Concurrent robots (goose users), each with one session.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    users: u64,
    /// Seconds to start every robot over (≥ 1). Per-step latencies and rates are
    /// taken from when every robot has its session until the first one stops.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..))]
    ramp_up: u64,
    /// Seconds to run with every robot started (the steady window).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    run_time: u64,
    /// Paced: one step per 1/step-hz s per robot; unpaced: as fast as answers come.
    #[arg(long, value_enum, default_value_t = Pacing::Paced)]
    pacing: Pacing,
    /// Steps per second per robot when paced (10: simulated time runs at real time).
    #[arg(long, default_value_t = 10.0)]
    step_hz: f64,
    /// Plans per second over the whole fleet (0: none).
    #[arg(long, default_value_t = 0.0)]
    plans_per_s: f64,
    /// Share of plans that are `probe`; the rest are `influence` (human speed → 18 m/s).
    #[arg(long, default_value_t = 0.5)]
    probe_share: f64,
    /// Stages K of each plan (small, for a fleet: 100 probe plans/s at K = 2 fit
    /// beside 10 000 obs/s on 2 cores, at K = 3 they do not; loadtests/README.md).
    #[arg(long, default_value_t = 2)]
    plan_horizon: u64,
    /// Steps each plan stage's action is held.
    #[arg(long, default_value_t = 5)]
    plan_hold: u64,
    /// Each robot reads its belief every this many steps (0: only the final check).
    #[arg(long, default_value_t = 50)]
    read_every: u64,
    /// Each robot also holds its session's event stream open and reads it
    /// (`GET /v1/sessions/{id}/events`), as a dashboard watching every robot would.
    #[arg(long)]
    streams: bool,
    /// |Φ|: values of the desired_velocity grid (0–36 m/s).
    #[arg(long, default_value_t = 30)]
    hypotheses: u64,
    /// The server's pid, to read its resident memory and CPU from /proc. Repeat it
    /// (or give a comma-separated list) for a deployment of several processes
    /// (replicas, Redis, nginx): the report gives their sum.
    #[arg(long, value_delimiter = ',')]
    server_pid: Vec<u32>,
    /// Write LABEL.json and LABEL.md into this directory.
    #[arg(long)]
    report: Option<PathBuf>,
    /// The run's name in the report and its file names.
    #[arg(long, default_value = "run")]
    label: String,
    /// Per-request timeout, s.
    #[arg(long, default_value_t = 30)]
    timeout: u64,
    /// Turn goose's own request metrics off (a message per request to goose's
    /// aggregator): less generator CPU; the report's figures are ours either way.
    #[arg(long)]
    no_goose_metrics: bool,
}

impl Args {
    fn check(&self) -> Result<(), String> {
        if !(self.step_hz.is_finite() && self.step_hz > 0.0) {
            return Err("--step-hz must be > 0".into());
        }
        if !(self.plans_per_s.is_finite() && self.plans_per_s >= 0.0) {
            return Err("--plans-per-s must be ≥ 0".into());
        }
        if !(0.0..=1.0).contains(&self.probe_share) {
            return Err("--probe-share must be in [0, 1]".into());
        }
        Ok(())
    }

    fn fleet_plan(&self) -> FleetPlan {
        FleetPlan {
            pacing: self.pacing,
            step_hz: self.step_hz,
            plans_per_s: self.plans_per_s,
            probe_share: self.probe_share,
            plan_horizon: self.plan_horizon,
            plan_hold: self.plan_hold,
            read_every: self.read_every,
            streams: self.streams,
            hypotheses: self.hypotheses,
            users: self.users,
            api_key: self.api_key.clone().filter(|k| !k.is_empty()),
        }
    }

    /// goose's own configuration: users, ramp-up, run time, host; no controllers
    /// (they would bind ports), no metric reset after the ramp-up (errors there
    /// count), and our report instead of goose's tables.
    fn goose_configuration(&self, host: &str) -> Result<GooseConfiguration, String> {
        let mut args: Vec<String> = [
            "--host",
            host,
            "--users",
            &self.users.to_string(),
            "--startup-time",
            &format!("{}s", self.ramp_up),
            "--run-time",
            &format!("{}s", self.run_time),
            "--timeout",
            &self.timeout.to_string(),
            "--no-telnet",
            "--no-websocket",
            "--no-reset-metrics",
            "--no-print-metrics",
            "--no-error-summary",
            "--quiet",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        if self.no_goose_metrics {
            args.push("--no-metrics".into());
        }
        GooseConfiguration::parse_args_default(&args).map_err(|e| e.to_string())
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Err(e) = args.check() {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let server = if args.embedded {
        match EmbeddedServer::start() {
            Ok(s) => Some(s),
            Err(e) => {
                eprintln!("error: cannot start the embedded server: {e}");
                return ExitCode::FAILURE;
            }
        }
    } else {
        None
    };
    let host = server
        .as_ref()
        .map_or_else(|| args.host.clone(), EmbeddedServer::url);
    let server_pids = if args.embedded {
        vec![std::process::id()]
    } else {
        args.server_pid.clone()
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .thread_name("loadgen")
        .enable_all()
        .build()
        .expect("a tokio runtime");
    let report = match runtime.block_on(run(&args, &host, &server_pids)) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    drop(server);
    println!("{}", report.markdown());
    if let Some(dir) = &args.report {
        if let Err(e) = report.write(dir) {
            eprintln!("error: cannot write the report to {}: {e}", dir.display());
            return ExitCode::FAILURE;
        }
    }
    if report.passed {
        ExitCode::SUCCESS
    } else {
        eprintln!(
            "FAIL: {} errors; checks: {:?}",
            report.errors, report.checks
        );
        ExitCode::FAILURE
    }
}

async fn run(args: &Args, host: &str, server_pids: &[u32]) -> Result<Report, String> {
    // Fail fast, before a fleet of users finds out one by one.
    let client = coax_client::Client::new(host).with_api_key(args.api_key.clone());
    client
        .healthy()
        .await
        .map_err(|e| format!("{host}/healthz: {e}"))?;
    client.authorized().await.map_err(|e| {
        let hint = if args.api_key.is_some() {
            "the API key given (--api-key or COAX_API_KEY) was refused"
        } else {
            "the server wants an API key: pass --api-key KEY or set COAX_API_KEY"
        };
        format!("{host}: {hint} ({e})")
    })?;
    let config = args.goose_configuration(host)?;
    let load_average_start = procfs::load_average();
    let started_unix_s = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let every = Duration::from_millis(250);
    let server_sampler =
        (!server_pids.is_empty()).then(|| procfs::Sampler::start(server_pids.to_vec(), every));
    let self_sampler =
        (!args.embedded).then(|| procfs::Sampler::start(vec![std::process::id()], every));

    let fleet = Fleet::install(args.fleet_plan());
    let metrics = GooseAttack::initialize_with_config(config)
        .map_err(|e| e.to_string())?
        .register_scenario(robot::scenario())
        .execute()
        .await
        .map_err(|e| e.to_string())?;

    let end = std::time::Instant::now();
    let (from, to) = fleet.steady_window().unwrap_or((end, end));
    let steady_s = to.duration_since(from).as_secs_f64();
    let mut host_steal_share = None;
    let mut summarise = |sampler: Option<procfs::Sampler>, pids: &[u32]| {
        let samples = sampler?.finish();
        host_steal_share = host_steal_share.or(procfs::steal_share(&samples, from, to));
        procfs::summarise(pids, &samples, from, to)
    };
    let server = summarise(server_sampler, server_pids);
    let load_generator = summarise(self_sampler, &[std::process::id()]);
    let endpoints = fleet.stats.summary(steady_s);
    let errors = fleet.stats.errors();
    let checks = fleet.checks.summary();
    let goose_requests = metrics
        .requests
        .iter()
        .map(|(name, r)| (name.clone(), (r.success_count, r.fail_count)))
        .collect();
    Ok(Report {
        label: args.label.clone(),
        command: redacted_command(std::env::args()),
        started_unix_s,
        target: host.to_string(),
        server_mode: if args.embedded {
            "embedded"
        } else {
            "external"
        },
        users: args.users as usize,
        ramp_up_s: args.ramp_up,
        run_time_s: args.run_time,
        fleet: args.fleet_plan(),
        steady_window_s: steady_s,
        load_average_start,
        load_average_end: procfs::load_average(),
        host_steal_share,
        endpoints,
        errors,
        passed: errors == 0 && checks.passed(),
        checks,
        server,
        load_generator,
        goose_requests,
    })
}

/// The command line for the report, with the value of `--api-key` replaced by
/// `KEY`: a report is shared, a key is not.
fn redacted_command(args: impl Iterator<Item = String>) -> String {
    let mut words = Vec::new();
    let mut hide_next = false;
    for word in args {
        if hide_next {
            words.push("KEY".to_string());
            hide_next = false;
        } else if word == "--api-key" {
            hide_next = true;
            words.push(word);
        } else if word.starts_with("--api-key=") {
            words.push("--api-key=KEY".to_string());
        } else {
            words.push(word);
        }
    }
    words.join(" ")
}

#[cfg(test)]
mod tests {
    use super::{redacted_command, Args};
    use clap::Parser;

    #[test]
    fn several_server_pids_are_taken_repeated_or_comma_separated() {
        let args = Args::try_parse_from([
            "coax-loadtests",
            "--server-pid",
            "11,12",
            "--server-pid",
            "13",
        ])
        .unwrap();
        assert_eq!(args.server_pid, vec![11, 12, 13]);
        let none = Args::try_parse_from(["coax-loadtests"]).unwrap();
        assert!(none.server_pid.is_empty());
        assert!(Args::try_parse_from(["coax-loadtests", "--server-pid", "1,x"]).is_err());
    }

    #[test]
    fn the_reports_command_line_never_holds_the_api_key() {
        let args = [
            "coax-loadtests",
            "--api-key",
            "s3cret",
            "--api-key=s3cret",
            "--users",
            "5",
        ];
        let line = redacted_command(args.iter().map(|s| s.to_string()));
        assert_eq!(line, "coax-loadtests --api-key KEY --api-key=KEY --users 5");
    }
}
