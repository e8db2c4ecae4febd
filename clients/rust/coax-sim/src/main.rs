//! `coax-sim`: run the ground-truth world without a server and look at it.
//!
//! ```text
//! coax-sim world scenario1 --controller hold --out out/s1 [--set human.v0=27]...
//! coax-sim config scenario2 [--set ...]      # print the full config as JSON
//! coax-sim paper [--server URL] [--out results] [--only velocity] [--set velocity.world.human.v0=27]
//! coax-sim study --scenario velocity --humans 30 --seeds 1,2,3 --out study/velocity
//! ```

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use coax::server::EmbeddedServer;
use coax_client::Client;
use coax_sim::controller::HoldSpeed;
use coax_sim::metrics::{class_series, RunSummary};
use coax_sim::output::{metrics_csv, trajectory_csv, write_figure, write_json, write_text};
use coax_sim::paper::PaperConfig;
use coax_sim::paper_run::{run_paper, summary_markdown};
use coax_sim::plot::{class_metric_chart, speeds_chart, ClassMetric};
use coax_sim::run::run;
use coax_sim::scenario::ScenarioConfig;
use coax_sim::study::policy::Policy;
use coax_sim::study::population::Kind as PopulationKind;
use coax_sim::study::report;
use coax_sim::study::session::parse_models;
use coax_sim::study::{parse_decisions, run_all, Scenario, StudyConfig, StudyPlan};
use std::io::IsTerminal;

#[derive(Parser)]
#[command(
    name = "coax-sim",
    version,
    about = "Ground-truth traffic world for Coax"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the world with a local robot controller and write CSV, JSON and SVG plots.
    World {
        /// `scenario1`, `scenario2`, or a path to a scenario JSON file.
        scenario: String,
        /// The robot's controller.
        #[arg(long, value_enum, default_value_t = ControllerKind::Hold)]
        controller: ControllerKind,
        /// Speed the hold controller keeps, m/s (default: the robot's initial speed).
        #[arg(long)]
        target: Option<f64>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Override a config field: `--set key.path=value` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// The paper's case studies against Coax: both scenarios, active and passive.
    /// Starts a Coax server inside this process unless `--server` names one.
    Paper {
        /// Use this Coax server instead of an embedded one (e.g. http://127.0.0.1:8080).
        #[arg(long)]
        server: Option<String>,
        /// API key for a server started with `--api-keys` (sent as `Authorization:
        /// Bearer`; default: `$COAX_API_KEY`).
        #[arg(long, env = "COAX_API_KEY", hide_env_values = true)]
        api_key: Option<String>,
        /// Output directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// A JSON file with the experiments (`coax-sim paper-config` prints the default).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Run only these experiments: velocity, headway, headway_paper,
        /// velocity_models (repeatable); headway and headway_paper bring their
        /// equal-start runs (headway_equal_start, headway_paper_equal_start).
        #[arg(long)]
        only: Vec<String>,
        /// Override a field: `--set velocity.world.human.v0=27` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// Does probing help? A seeded population of humans through every policy, paired,
    /// with 95 % confidence intervals: writes study.json, study.md and SVG plots.
    Study {
        /// `velocity` (scenario 1) or `headway` (scenario 2).
        #[arg(long)]
        scenario: String,
        /// Number of humans.
        #[arg(long, default_value_t = 30)]
        humans: usize,
        /// Seed of the population, the noise and the `random` policy.
        #[arg(long, default_value_t = 1, conflicts_with = "seeds")]
        seed: u64,
        /// Several seeds, comma-separated (e.g. 1,2,3): one population of `--humans`
        /// per seed, pooled into one report with per-seed figures.
        #[arg(long)]
        seeds: Option<String>,
        /// The drivers: drawn (IDM drivers whose T, a, b are drawn while the model
        /// assumes fixed values), matched (IDM drivers with the model's T, a, b) or
        /// wrong-family (drivers of neither model family).
        #[arg(long, default_value = "drawn")]
        population: String,
        /// Nuisance parameters to estimate jointly with the scenario's, comma-separated:
        /// time_gap (velocity only), a_max, b, rationality; 5 grid values each, spanning
        /// the population's range (rationality 0.1…10, log-spaced).
        #[arg(long)]
        estimate: Option<String>,
        /// σ of the human's action noise, m/s².
        #[arg(long, default_value_t = 0.1)]
        noise: f64,
        /// Policies, comma-separated (default: all of the scenario's): active, passive,
        /// passive-early, excite, random, oracle, always (scenario 1 only).
        #[arg(long)]
        policies: Option<String>,
        /// Decision rules each policy runs with, comma-separated: point (scenario 1:
        /// the MAP against the 23 m/s cutoff; scenario 2: the gap from the MAP),
        /// belief (scenario 1: expected gain against expected cost; scenario 2: the
        /// gap from the 90th percentile). Default: the paper job's, point for
        /// velocity, belief for headway.
        #[arg(long)]
        decisions: Option<String>,
        /// The model(s) the robot assumes: features, idm (default: the paper job's,
        /// features for velocity, idm for headway).
        #[arg(long)]
        models: Option<String>,
        /// Use this Coax server instead of an embedded one.
        #[arg(long)]
        server: Option<String>,
        /// API key for a server started with `--api-keys` (sent as `Authorization:
        /// Bearer`; default: `$COAX_API_KEY`).
        #[arg(long, env = "COAX_API_KEY", hide_env_values = true)]
        api_key: Option<String>,
        /// Runs in parallel (default: the number of CPUs).
        #[arg(long)]
        jobs: Option<usize>,
        /// Override a field of every run's session config:
        /// `--set belief.evidence=tempered` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Print the paper experiments' full config (after `--set`s) as JSON.
    PaperConfig {
        /// Override a field before printing: `--set velocity.world.human.v0=27`
        /// (repeatable; the keys are the printed JSON's paths).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// Print a scenario's full config (after `--set`s) as JSON.
    Config {
        /// `scenario1`, `scenario2`, or a path to a scenario JSON file.
        scenario: String,
        /// Override a field before printing: `--set human.v0=27` (repeatable; the
        /// keys are the printed JSON's paths).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum ControllerKind {
    /// Hold a constant speed (the passive robot).
    Hold,
}

fn main() -> ExitCode {
    match execute(Cli::parse().command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("coax-sim: {e}");
            ExitCode::FAILURE
        }
    }
}

type Error = Box<dyn std::error::Error>;

fn execute(command: Command) -> Result<(), Error> {
    match command {
        Command::Paper {
            server,
            api_key,
            out,
            config,
            only,
            sets,
        } => paper(
            Server::new(server, api_key),
            &out,
            config.as_deref(),
            &only,
            &sets,
        ),
        Command::Study {
            scenario,
            humans,
            seed,
            seeds,
            population,
            estimate,
            noise,
            policies,
            decisions,
            models,
            server,
            api_key,
            jobs,
            sets,
            out,
        } => {
            let scenario = Scenario::parse(&scenario)?;
            let policies = match &policies {
                Some(text) => Policy::parse_list(text, scenario)?,
                None => Policy::all_for(scenario),
            };
            let decisions = match &decisions {
                Some(text) => parse_decisions(text)?,
                None => vec![scenario.paper_rule()],
            };
            let models = match &models {
                Some(text) => parse_models(text)?,
                None => scenario.default_models(),
            };
            let jobs =
                jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()));
            let seeds = match &seeds {
                Some(text) => parse_seeds(text)?,
                None => vec![seed],
            };
            let estimate: Vec<String> = estimate
                .as_deref()
                .unwrap_or("")
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect();
            let config = StudyConfig {
                scenario,
                humans,
                seed: seeds[0],
                noise,
                policies,
                decisions,
                models,
                population: PopulationKind::parse(&population)?,
                estimate,
                session_sets: sets,
                jobs,
            };
            study(Server::new(server, api_key), config, &seeds, &out)
        }
        Command::PaperConfig { sets } => {
            let config = PaperConfig::load(None, &sets)?;
            println!("{}", serde_json::to_string_pretty(&config)?);
            Ok(())
        }
        Command::Config { scenario, sets } => {
            let config = ScenarioConfig::load(&scenario, &sets)?;
            println!("{}", serde_json::to_string_pretty(&config)?);
            Ok(())
        }
        Command::World {
            scenario,
            controller: ControllerKind::Hold,
            target,
            out,
            sets,
        } => {
            let config = ScenarioConfig::load(&scenario, &sets)?;
            let mut controller = HoldSpeed::new(target.unwrap_or(config.robot.v));
            let mut world = config.build()?;
            let result = run(&mut world, &mut controller, config.steps());
            write_outputs(&out, &config, &result)?;
            println!(
                "{}: {} steps, {:.1} s simulated, outputs in {}",
                config.name,
                result.series.samples.len() - 1,
                result.series.end_time(),
                out.display()
            );
            match &result.stop {
                None => Ok(()),
                Some(stop) => Err(stop.to_string().into()),
            }
        }
    }
}

/// Which Coax server to use: `--server`'s (with its `--api-key`), or an embedded one.
struct Server {
    url: Option<String>,
    api_key: Option<String>,
}

impl Server {
    fn new(url: Option<String>, api_key: Option<String>) -> Self {
        Self { url, api_key }
    }
}

/// A Coax server to talk to: an embedded one, or `--server`'s with a runtime to
/// block on, and a client of it that has been let in.
struct Connection {
    _embedded: Option<EmbeddedServer>,
    _runtime: Option<tokio::runtime::Runtime>,
    url: String,
    handle: tokio::runtime::Handle,
    client: Client,
}

fn connect(server: Server) -> Result<Connection, Error> {
    let (embedded, runtime, url, handle) = match server.url {
        Some(url) => {
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(1)
                .enable_all()
                .build()?;
            let handle = runtime.handle().clone();
            (None, Some(runtime), url, handle)
        }
        None => {
            let embedded = EmbeddedServer::start()?;
            let (url, handle) = (embedded.url(), embedded.runtime().handle().clone());
            (Some(embedded), None, url, handle)
        }
    };
    let client = Client::new(url.clone()).with_api_key(server.api_key.clone());
    handle
        .block_on(client.ready())
        .map_err(|e| format!("Coax at {url} is not ready: {e}"))?;
    handle.block_on(client.authorized()).map_err(|e| {
        let hint = if server.api_key.is_some() {
            "the API key given (--api-key or COAX_API_KEY) was refused"
        } else {
            "the server wants an API key: pass --api-key KEY or set COAX_API_KEY"
        };
        format!("Coax at {url}: {hint} ({e})")
    })?;
    Ok(Connection {
        _embedded: embedded,
        _runtime: runtime,
        url,
        handle,
        client,
    })
}

/// `1,2,3` as seeds: at least one, none twice.
fn parse_seeds(text: &str) -> Result<Vec<u64>, String> {
    let mut seeds = Vec::new();
    for part in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let seed: u64 = part
            .parse()
            .map_err(|_| format!("--seeds: {part:?} is not a seed (a whole number ≥ 0)"))?;
        if seeds.contains(&seed) {
            return Err(format!("--seeds: {seed} is listed twice"));
        }
        seeds.push(seed);
    }
    if seeds.is_empty() {
        return Err("--seeds: give at least one seed".into());
    }
    Ok(seeds)
}

fn study(server: Server, config: StudyConfig, seeds: &[u64], out: &Path) -> Result<(), Error> {
    let mut command = format!(
        "coax-sim study --scenario {} --humans {} --seeds {} --noise {} --policies {} --decisions {} --models {} --population {}",
        config.scenario.name(),
        config.humans,
        seeds.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(","),
        config.noise,
        config.policies.iter().map(|p| p.name()).collect::<Vec<_>>().join(","),
        config.decisions.iter().map(|d| d.name()).collect::<Vec<_>>().join(","),
        config.models.iter().map(|m| m.name()).collect::<Vec<_>>().join(","),
        config.population.name(),
    );
    if !config.estimate.is_empty() {
        command.push_str(&format!(" --estimate {}", config.estimate.join(",")));
    }
    let plans = seeds
        .iter()
        .map(|&seed| {
            StudyPlan::new(StudyConfig {
                seed,
                ..config.clone()
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let c = connect(server)?;
    let client = &c.client;
    let runs = plans.len() * config.humans * config.arms().len();
    eprintln!(
        "coax-sim: Coax at {}; {runs} runs, {} at a time; writing {}",
        c.url,
        config.jobs,
        out.display()
    );
    let started = std::time::Instant::now();
    let progress = std::io::stderr().is_terminal();
    let mut results = Vec::with_capacity(runs);
    for plan in &plans {
        results.extend(run_all(client, &c.handle, plan, progress).map_err(|e| e.to_string())?);
    }
    let study = report::study(&plans, results);
    report::write(out, &study, &command).map_err(|e| e.to_string())?;
    print!("{}", report::markdown(&study, &command));
    let wall = started.elapsed().as_secs_f64();
    eprintln!(
        "coax-sim: {runs} runs in {wall:.1} s ({:.0} runs a minute)",
        runs as f64 / wall * 60.0
    );
    let failures: Vec<String> = study
        .runs
        .iter()
        .filter(|r| r.collision || !r.errors.is_empty())
        .map(|r| {
            format!(
                "seed {} human {} {}: collision {}, errors {:?}",
                r.seed,
                r.human,
                r.policy.name(),
                r.collision,
                r.errors
            )
        })
        .collect();
    if failures.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{} run(s) collided or saw server errors:\n{}",
            failures.len(),
            failures.join("\n")
        )
        .into())
    }
}

fn paper(
    server: Server,
    out: &Path,
    config: Option<&Path>,
    only: &[String],
    sets: &[String],
) -> Result<(), Error> {
    PaperConfig::check_only(only)?;
    let config = PaperConfig::load(config, sets)?;
    // The embedded server and its runtime live until the runs are over.
    let c = connect(server)?;
    eprintln!("coax-sim: Coax at {}; writing {}", c.url, out.display());
    let summary = run_paper(&c.client, &c.handle, &config, only, out).map_err(|e| e.to_string())?;
    print!("{}", summary_markdown(&summary));
    let failures: Vec<String> = summary
        .experiments
        .iter()
        .flat_map(|(name, runs)| {
            runs.iter()
                .filter(|(_, r)| r.collisions > 0 || !r.errors.is_empty())
                .map(move |(approach, r)| {
                    format!(
                        "{name} {approach}: {} collision(s), errors: {:?}",
                        r.collisions, r.errors
                    )
                })
        })
        .collect();
    if failures.is_empty() {
        Ok(())
    } else {
        Err(failures.join("\n").into())
    }
}

fn write_outputs(
    out: &Path,
    config: &ScenarioConfig,
    result: &coax_sim::run::Run,
) -> Result<(), Error> {
    let classes = class_series(&result.series);
    write_json(&out.join("config.json"), config)?;
    write_text(&out.join("trajectory.csv"), &trajectory_csv(&result.series))?;
    write_text(&out.join("metrics.csv"), &metrics_csv(&classes))?;
    let summary = RunSummary::new(
        &config.name,
        &result.series,
        result.stop.as_ref().map(|e| e.to_string()),
    );
    write_json(&out.join("summary.json"), &summary)?;
    let runs = [("hold", classes.as_slice())];
    let name = &config.name;
    write_figure(
        &out.join("velocity_deviation.svg"),
        &class_metric_chart(
            &format!("{name}: velocity deviation"),
            ClassMetric::VelocityDeviation,
            &runs,
            &[],
        )?,
    )?;
    write_figure(
        &out.join("cumulative_control.svg"),
        &class_metric_chart(
            &format!("{name}: cumulative absolute control"),
            ClassMetric::CumulativeControl,
            &runs,
            &[],
        )?,
    )?;
    write_figure(
        &out.join("speeds.svg"),
        &speeds_chart(&format!("{name}: speeds"), &result.series)?,
    )?;
    Ok(())
}
