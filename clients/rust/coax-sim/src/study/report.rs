//! The study's outputs: `study.json` (every run, the per-policy summary, the paired
//! differences, decision quality per bin of the truth), `study.md` (the tables) and
//! SVG plots. Nothing here depends on the clock: the same seed gives the same bytes.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::coax_robot::{DecisionRule, SpeedBand};
use crate::output::{write_figure, write_json, write_text};
use crate::plot::{band_chart, BandCurve};

use super::measure::{metrics, time_key, Kind as MetricKind, RunResult};
use super::policy::{band, Policy, EARLIEST_DECISION_S};
use super::population::{Human, Kind};
use super::stats::{self, Interval};
use super::{Scenario, StudyConfig, StudyPlan, TIMES};

type Error = Box<dyn std::error::Error + Send + Sync>;

/// Decision quality in one bin of the truth, per policy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bin {
    /// The bin [lo, hi) of the estimated parameter's truth.
    pub lo: f64,
    pub hi: f64,
    /// Per policy: accuracy (Wilson) and regret (t).
    pub policies: BTreeMap<String, BinCell>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BinCell {
    pub accuracy: Interval,
    pub regret: Interval,
}

/// Who the drivers are and what the robot's model knows of them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Drivers {
    pub kind: Kind,
    /// The human-model parameters drawn per human (`v0`, `T`, `a`, `b`).
    pub drawn: Vec<String>,
    /// The nuisance parameters the model holds fixed, with the values it assumes.
    pub assumed: BTreeMap<String, f64>,
    /// The parameters the session estimates (the scenario's first).
    pub estimated: Vec<String>,
    /// All of it in words.
    pub description: String,
}

/// The summary of one seed's runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedSummary {
    pub summary: BTreeMap<String, BTreeMap<String, Interval>>,
    pub paired: BTreeMap<String, BTreeMap<String, Interval>>,
}

/// `study.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Study {
    pub scenario: Scenario,
    /// The seeds pooled (each a population of `humans`).
    pub seeds: Vec<u64>,
    /// Humans per seed.
    pub humans: usize,
    /// σ of the human's action noise, m/s².
    pub noise_sigma: f64,
    pub models: Vec<String>,
    pub policies: Vec<Policy>,
    /// The decision rules the policies ran with.
    pub decisions: Vec<DecisionRule>,
    /// The report's columns: each policy under each rule
    /// ([`StudyConfig::label`]: `active/belief`, or the policy alone with one rule).
    pub arms: Vec<String>,
    /// The estimated parameter.
    pub parameter: String,
    pub drivers: Drivers,
    /// The credible intervals' level (the session's).
    pub level: f64,
    /// The times the belief is read at, s (and at the decision).
    pub times: Vec<f64>,
    /// The robot's speed band, m/s.
    pub band: SpeedBand,
    /// The decision rule every policy shares, in words.
    pub rule: String,
    /// Every human's draw, seed by seed.
    pub population: Vec<Human>,
    pub runs: Vec<RunResult>,
    /// Pooled over the seeds: `{policy: {metric: {mean, ci95, n}}}`.
    pub summary: BTreeMap<String, BTreeMap<String, Interval>>,
    /// Pooled: `{"A-vs-B": {metric: {mean, ci95, n}}}`, paired `A − B` per (seed,
    /// human): `active` − every other policy under each rule (`active-vs-passive`,
    /// or `active/belief-vs-passive/belief`), and with several rules each policy's
    /// `belief` − `point` (`active/belief-vs-active/point`).
    pub paired: BTreeMap<String, BTreeMap<String, Interval>>,
    /// Each seed's own summary and paired differences, keyed by the seed.
    pub per_seed: BTreeMap<String, SeedSummary>,
    /// Per policy, the PIT of the scenario's parameter at the decision in ten bins of
    /// 0.1 (uniform if the belief is calibrated).
    pub pit_histogram: BTreeMap<String, [usize; 10]>,
    pub bins: Vec<Bin>,
}

/// The decision rule, in words.
pub fn rule(scenario: Scenario) -> String {
    let common = format!(
        "decide at the first convergence after {EARLIEST_DECISION_S:.0} s (the MAP unchanged for 10 s, \
         holding at least 0.5 of the mass), at {} s at the latest; passive-early and oracle decide at \
         {EARLIEST_DECISION_S:.0} s",
        match scenario {
            Scenario::Velocity => 50,
            Scenario::Headway => 70,
        }
    );
    match scenario {
        Scenario::Velocity => format!(
            "{common}; influence (block at 17 m/s beside the widest inner-lane gap) — `point`: iff the \
             MAP desired speed is at least 23 m/s; `belief`: iff P·gain > (1 − P)·cost, P the belief's \
             mass on v0 ≥ 23 m/s, gain the inner lane's mean speed minus the 20 m/s cruise the human is \
             held at, cost the robot's and the human's speed lost to the block (4 and 6 m/s: P > 0.6) \
             (oracle: the true v0; always: every human)"
        ),
        Scenario::Headway => format!(
            "{common}; hold a gap of s0 + T·20 m/s + 15 m in lane 1 until the human merges into it, T \
             the belief's MAP (`point`) or 90th percentile (`belief`) (oracle: the true T)"
        ),
    }
}

/// Per metric, its kind and its value per unit (NaN where missing), for one policy;
/// `unit` numbers a run's (seed, human).
fn table(
    scenario: Scenario,
    units: usize,
    runs: &[&RunResult],
    unit: &impl Fn(&RunResult) -> usize,
) -> BTreeMap<String, (MetricKind, Vec<f64>)> {
    let mut out: BTreeMap<String, (MetricKind, Vec<f64>)> = BTreeMap::new();
    for r in runs {
        for (name, kind, value) in metrics(scenario, r) {
            let entry = out
                .entry(name)
                .or_insert_with(|| (kind, vec![f64::NAN; units]));
            entry.1[unit(r)] = value;
        }
    }
    out
}

type Summaries = (
    BTreeMap<String, BTreeMap<String, Interval>>,
    BTreeMap<String, BTreeMap<String, Interval>>,
);

/// Per arm each metric's interval, and the paired differences ([`Study::paired`]).
fn summarise(
    config: &StudyConfig,
    runs: &[&RunResult],
    units: usize,
    unit: &impl Fn(&RunResult) -> usize,
) -> Summaries {
    let scenario = config.scenario;
    let tables: BTreeMap<String, BTreeMap<String, (MetricKind, Vec<f64>)>> = config
        .arms()
        .into_iter()
        .map(|a| {
            let label = config.label(a);
            let rs: Vec<&RunResult> = runs.iter().copied().filter(|r| r.arm == label).collect();
            (label, table(scenario, units, &rs, unit))
        })
        .collect();
    let summary = tables
        .iter()
        .map(|(label, t)| {
            let s = t
                .iter()
                .map(|(name, (kind, values))| (name.clone(), interval(*kind, values)))
                .collect();
            (label.clone(), s)
        })
        .collect();
    let mut paired = BTreeMap::new();
    let mut pair = |a: &str, b: &str| {
        let (Some(ta), Some(tb)) = (tables.get(a), tables.get(b)) else {
            return;
        };
        let d = ta
            .iter()
            .filter_map(|(name, (_, x))| {
                let (_, y) = tb.get(name)?;
                Some((name.clone(), stats::paired(x, y)))
            })
            .collect();
        paired.insert(format!("{a}-vs-{b}"), d);
    };
    let arms = config.arms();
    for &rule in &config.decisions {
        let active = config.label(super::Arm {
            policy: Policy::Active,
            rule,
        });
        for other in arms
            .iter()
            .filter(|a| a.policy != Policy::Active && (a.rule == rule || !a.policy.reads_belief()))
        {
            pair(&active, &config.label(*other));
        }
    }
    if config.decisions.len() > 1 {
        for &policy in config.policies.iter().filter(|p| p.reads_belief()) {
            let label = |rule| config.label(super::Arm { policy, rule });
            pair(&label(DecisionRule::Belief), &label(DecisionRule::Point));
        }
    }
    (summary, paired)
}

fn interval(kind: MetricKind, values: &[f64]) -> Interval {
    match kind {
        MetricKind::Proportion => stats::proportion(values),
        MetricKind::Mean => stats::mean_ci(values),
    }
}

/// The bins of the truth: scenario 1 around the 23 m/s cutoff, scenario 2 by 0.5 s.
pub fn bin_edges(scenario: Scenario) -> Vec<f64> {
    match scenario {
        Scenario::Velocity => vec![20.0, 21.5, 23.0, 24.5, 26.0, 29.0, 32.0],
        Scenario::Headway => vec![1.0, 1.5, 2.0, 2.5],
    }
}

/// Who the drivers of `plan` are (module docs of `population.rs`), in data and words.
pub fn drivers(plan: &StudyPlan) -> Drivers {
    let c = &plan.config;
    let h = &plan.session.human;
    let main = c.scenario.parameter();
    let estimated: Vec<String> = plan.estimated.iter().map(|e| e.name.clone()).collect();
    // (wire name, symbol, the population's range, the model's fixed value)
    let nuisance: Vec<(&str, &str, &str, f64)> = match c.scenario {
        Scenario::Velocity => vec![
            ("time_gap", "T", "U(1, 2) s", h.time_gap),
            ("a_max", "a", "U(0.6, 1.2) m/s²", h.a_max),
            ("b", "b", "U(1.2, 2.0) m/s²", h.b),
        ],
        Scenario::Headway => vec![
            ("a_max", "a", "U(0.6, 1.2) m/s²", h.a_max),
            ("b", "b", "U(1.2, 2.0) m/s²", h.b),
        ],
    };
    let mut drawn: Vec<String> = vec![match c.scenario {
        Scenario::Velocity => "v0".into(),
        Scenario::Headway => "T".into(),
    }];
    let mut assumed = BTreeMap::new();
    let mut words = Vec::new();
    for (name, symbol, range, fixed) in &nuisance {
        let is_estimated = estimated.iter().any(|e| e == name);
        let is_drawn = c.population != Kind::Matched;
        if is_drawn {
            drawn.push(symbol.to_string());
        }
        if !is_estimated {
            assumed.insert(name.to_string(), *fixed);
        }
        words.push(match (is_drawn, is_estimated) {
            (true, true) => format!("{symbol} drawn from {range}, estimated"),
            (true, false) => format!("{symbol} drawn from {range}, assumed {fixed} by the model"),
            (false, true) => format!("{symbol} = {fixed} (the model's value), estimated"),
            (false, false) => format!("{symbol} = {fixed}, as the model assumes"),
        });
    }
    let driver = match c.population {
        Kind::Drawn => "IDM drivers",
        Kind::Matched => "IDM drivers with the model's nuisance values",
        Kind::WrongFamily => {
            "drivers of neither family (constant-acceleration approach to v0, linear \
             time-gap follower, reaction delay τ ~ U(0.3, 1.0) s; population.rs)"
        }
    };
    let extra: Vec<&String> = estimated.iter().filter(|e| *e != main).collect();
    let description = format!(
        "population `{}`: {driver}; {}{}",
        c.population.name(),
        words.join("; "),
        if extra.is_empty() {
            String::new()
        } else {
            format!(
                "; estimated jointly with `{main}`: {}",
                extra
                    .iter()
                    .map(|e| format!("`{e}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    );
    Drivers {
        kind: c.population,
        drawn,
        assumed,
        estimated,
        description,
    }
}

/// Per policy, the PIT at the decision in ten bins.
fn pit_histogram(
    arms: &[String],
    runs: &[RunResult],
    parameter: &str,
) -> BTreeMap<String, [usize; 10]> {
    arms.iter()
        .map(|p| {
            let mut counts = [0; 10];
            for r in runs.iter().filter(|r| r.arm == *p) {
                if let Some(&u) = r.at.get("decision").and_then(|a| a.pit.get(parameter)) {
                    counts[((u * 10.0).floor().max(0.0) as usize).min(9)] += 1;
                }
            }
            (p.clone(), counts)
        })
        .collect()
}

/// Summarises the runs of one or more seeds: `plans` share everything but the seed,
/// `runs` are every plan's, in (seed, human, policy) order.
pub fn study(plans: &[StudyPlan], runs: Vec<RunResult>) -> Study {
    let plan = &plans[0];
    let c = &plan.config;
    let seeds: Vec<u64> = plans.iter().map(|p| p.config.seed).collect();
    let position = |seed: u64| seeds.iter().position(|&s| s == seed).unwrap_or(0);
    let unit = |r: &RunResult| position(r.seed) * c.humans + r.human;
    let all: Vec<&RunResult> = runs.iter().collect();
    let (summary, paired) = summarise(c, &all, seeds.len() * c.humans, &unit);
    let per_seed = seeds
        .iter()
        .map(|&seed| {
            let mine: Vec<&RunResult> = runs.iter().filter(|r| r.seed == seed).collect();
            let (summary, paired) = summarise(c, &mine, c.humans, &|r: &RunResult| r.human);
            (seed.to_string(), SeedSummary { summary, paired })
        })
        .collect();
    let arms: Vec<String> = c.arms().into_iter().map(|a| c.label(a)).collect();
    let by_policy: BTreeMap<&String, Vec<&RunResult>> = arms
        .iter()
        .map(|a| (a, runs.iter().filter(|r| r.arm == *a).collect()))
        .collect();
    let edges = bin_edges(c.scenario);
    let bins = edges
        .windows(2)
        .map(|w| {
            let (lo, hi) = (w[0], w[1]);
            let last = hi == *edges.last().expect("edges");
            let inside =
                |r: &&&RunResult| r.truth >= lo && (r.truth < hi || (last && r.truth <= hi));
            let policies = by_policy
                .iter()
                .map(|(p, rs)| {
                    let chosen: Vec<&&RunResult> = rs.iter().filter(inside).collect();
                    let correct: Vec<f64> = chosen
                        .iter()
                        .map(|r| {
                            r.decision
                                .as_ref()
                                .map_or(f64::NAN, |d| f64::from(u8::from(d.correct)))
                        })
                        .collect();
                    let regret: Vec<f64> = chosen
                        .iter()
                        .map(|r| r.regret.unwrap_or(f64::NAN))
                        .collect();
                    (
                        p.to_string(),
                        BinCell {
                            accuracy: stats::proportion(&correct),
                            regret: stats::mean_ci(&regret),
                        },
                    )
                })
                .collect();
            Bin { lo, hi, policies }
        })
        .collect();
    Study {
        scenario: c.scenario,
        seeds,
        humans: c.humans,
        noise_sigma: c.noise,
        models: c.models.iter().map(|m| m.name().to_string()).collect(),
        policies: c.policies.clone(),
        decisions: c.decisions.clone(),
        arms: arms.clone(),
        parameter: c.scenario.parameter().to_string(),
        drivers: drivers(plan),
        level: plan.level,
        times: TIMES.to_vec(),
        band: band(c.scenario),
        rule: rule(c.scenario),
        population: plans.iter().flat_map(|p| p.population.clone()).collect(),
        pit_histogram: pit_histogram(&arms, &runs, c.scenario.parameter()),
        runs,
        summary,
        paired,
        per_seed,
        bins,
    }
}

/// A summarised value as "m [lo, hi]", with "(n k)" when n is not `humans`.
pub fn cell(i: &Interval, digits: usize, humans: usize) -> String {
    let Some(mean) = i.mean else {
        return "–".into();
    };
    let mut s = format!("{mean:.digits$}");
    if let Some([lo, hi]) = i.ci95 {
        let _ = write!(s, " [{lo:.digits$}, {hi:.digits$}]");
    }
    if i.n != humans {
        let _ = write!(s, " (n {})", i.n);
    }
    s
}

/// The metrics `study.md` shows, with their labels.
pub fn shown(scenario: Scenario) -> Vec<(&'static str, &'static str)> {
    let mut m = vec![
        ("decision_correct", "decision right"),
        ("influenced", "influenced"),
        ("regret", "regret vs oracle"),
        ("decision_time_s", "decision time (s)"),
        (
            "robot_lead_at_decision_m",
            "robot's rear ahead of the human's front at decision (m)",
        ),
        ("abs_error_map_at_decision", "|MAP − truth| at decision"),
        ("abs_error_mean_at_decision", "|mean − truth| at decision"),
        ("entropy_at_decision", "entropy at decision (nats)"),
        (
            "covers_truth_at_decision",
            "credible interval covers truth at decision",
        ),
        (
            "interval_width_at_decision",
            "credible interval width at decision",
        ),
        (
            "pit_at_decision",
            "PIT (posterior CDF at truth) at decision",
        ),
        (
            "fit_alarm_by_decision",
            "fit alarm at some step by the decision",
        ),
        (
            "covered_or_flagged_at_decision",
            "interval covers truth at decision, or fit alarm by then",
        ),
        ("merged", "human changed lanes"),
    ];
    match scenario {
        Scenario::Velocity => {
            m.push(("human_speed_gain", "human speed gain (m/s)"));
            m.push(("human_final_speed", "human speed, last 20 s (m/s)"));
            m.push(("robot_cost", "robot speed loss after decision (m/s)"));
            m.push(("regret_robot_cost", "robot speed loss vs oracle (m/s)"));
        }
        Scenario::Headway => {
            m.push(("gap_target_m", "target gap (m)"));
            m.push(("gap_required_m", "gap the human needs (m)"));
            m.push(("gap_opened_m", "gap opened (m)"));
            m.push((
                "robot_effort_manoeuvre",
                "robot Σ|a|·dt decision → merge (m/s)",
            ));
            m.push(("time_to_merge_s", "decision → merge (s)"));
            m.push(("merge_min_gap_m", "min gap, merge + 5 s (m)"));
            m.push(("merge_min_ttc_s", "min time-to-collision, merge + 5 s (s)"));
        }
    }
    m.extend([
        ("control_total", "Σ|a|·dt robot+human+bg (m/s)"),
        ("control_robot", "Σ|a|·dt robot (m/s)"),
        ("control_human", "Σ|a|·dt human (m/s)"),
        (
            "robot_effort_gathering",
            "robot Σ|a|·dt until decision (m/s)",
        ),
        (
            "robot_speed_gathering_min",
            "robot min speed until decision (m/s)",
        ),
        (
            "robot_speed_gathering_max",
            "robot max speed until decision (m/s)",
        ),
        ("in_band", "robot stayed in band until decision"),
        ("robot_speed_min", "robot min speed, whole run (m/s)"),
        ("robot_speed_max", "robot max speed, whole run (m/s)"),
        ("collision", "collision"),
        ("min_ttc_s", "min time-to-collision (s)"),
        ("min_gap_m", "min gap (m)"),
    ]);
    m
}

/// A table cell's text with its `|` escaped, so that `|MAP − truth|` stays in one cell.
fn escape(text: &str) -> String {
    text.replace('|', "\\|")
}

/// `study.md`: the setup and the tables. `command` is the command line that made it.
pub fn markdown(s: &Study, command: &str) -> String {
    let n = s.humans * s.seeds.len();
    let mut md = format!("# coax-sim study: {}\n\n`{command}`\n\n", s.scenario.name());
    let seeds: Vec<String> = s.seeds.iter().map(|x| x.to_string()).collect();
    let _ = writeln!(
        md,
        "{} humans × {} seed(s) ({}) = N {n}, action noise σ = {} m/s², models {}, estimating `{}`; robot speed band \
         {}–{} m/s (`active`'s plans are kept in it by the server, every other gathering action is clamped into it).\n\n\
         Drivers: {}.\n\nDecision rule: {}.\n",
        s.humans,
        s.seeds.len(),
        seeds.join(", "),
        s.noise_sigma,
        s.models.join(","),
        s.drivers.estimated.join("`, `"),
        s.band.min,
        s.band.max,
        s.drivers.description,
        s.rule
    );
    md.push_str("Means with 95 % CIs (t for means, Wilson for proportions), pooled over the seeds (paired per seed and human); \"(n k)\" where fewer than all N have the value.\n\n");
    let policies: Vec<&str> = s.arms.iter().map(String::as_str).collect();
    // A row's cells: `metric` per policy, pooled.
    let per_policy = |metric: &str| -> String {
        let cells: Vec<String> = policies
            .iter()
            .map(|p| {
                s.summary
                    .get(*p)
                    .and_then(|m| m.get(metric))
                    .map_or("–".into(), |i| cell(i, 2, n))
            })
            .collect();
        cells.join(" | ")
    };
    let header = |md: &mut String, first: &str, cols: &[String]| {
        let _ = writeln!(md, "| {first} | {} |", cols.join(" | "));
        let _ = writeln!(md, "|---|{}", "---|".repeat(cols.len()));
    };
    md.push_str("## Per policy\n\n");
    header(
        &mut md,
        "metric",
        &policies.iter().map(|p| p.to_string()).collect::<Vec<_>>(),
    );
    for (key, label) in shown(s.scenario) {
        let _ = writeln!(md, "| {} | {} |", escape(label), per_policy(key));
    }
    // One row per (metric, label): the paired differences active − X of every X.
    let paired = |md: &mut String, title: &str, first: &str, rows: &[(String, String)]| {
        if s.paired.is_empty() {
            return;
        }
        let _ = write!(md, "\n## {title}\n\n");
        let names: Vec<&String> = s.paired.keys().collect();
        let cols: Vec<String> = names.iter().map(|k| k.replace("-vs-", " − ")).collect();
        header(md, first, &cols);
        for (metric, label) in rows {
            let cells: Vec<String> = names
                .iter()
                .map(|k| {
                    s.paired[*k]
                        .get(metric.as_str())
                        .map_or("–".into(), |i| cell(i, 2, n))
                })
                .collect();
            let _ = writeln!(md, "| {label} | {} |", cells.join(" | "));
        }
    };
    let rows: Vec<(String, String)> = shown(s.scenario)
        .into_iter()
        .map(|(key, label)| (key.to_string(), escape(label)))
        .collect();
    paired(
        &mut md,
        "Paired differences A − B (same humans, same noise)",
        "metric",
        &rows,
    );
    let mut keys: Vec<String> = s.times.iter().map(|&t| time_key(t)).collect();
    keys.push("decision".into());
    let over_time = |md: &mut String, title: &str, metric: &str| {
        let _ = write!(md, "\n## {title}\n\n");
        header(
            md,
            "t (s)",
            &policies.iter().map(|p| p.to_string()).collect::<Vec<_>>(),
        );
        for key in &keys {
            let _ = writeln!(
                md,
                "| {key} | {} |",
                per_policy(&format!("{metric}_at_{key}"))
            );
        }
    };
    over_time(&mut md, "|MAP − truth| over time", "abs_error_map");
    over_time(&mut md, "Entropy over time (nats)", "entropy");
    let level = format!("{:.0} %", 100.0 * s.level);
    over_time(
        &mut md,
        &format!("Honesty: the {level} credible interval covers the truth (Wilson 95 % CI)"),
        "covers_truth",
    );
    over_time(
        &mut md,
        &format!("Honesty: {level} credible interval width"),
        "interval_width",
    );
    over_time(
        &mut md,
        "Honesty: PIT, the posterior CDF at the truth (0.5 on average if calibrated)",
        "pit",
    );
    if s.summary
        .values()
        .any(|m| m.get("fit_flagged_at_decision").is_some_and(|i| i.n > 0))
    {
        over_time(
            &mut md,
            "Honesty: the server's model-fit alarm (share of runs flagged, Wilson 95 % CI)",
            "fit_flagged",
        );
    }
    if s.summary.values().any(|m| {
        m.get("evidence_weight_at_decision")
            .is_some_and(|i| i.n > 0)
    }) {
        over_time(
            &mut md,
            "Honesty: the weight η of one observation (1: counted fully)",
            "evidence_weight",
        );
    }
    let rows: Vec<(String, String)> = keys
        .iter()
        .map(|key| (format!("covers_truth_at_{key}"), key.clone()))
        .collect();
    paired(
        &mut md,
        "Honesty: paired differences of coverage, active − X",
        "t (s)",
        &rows,
    );
    md.push_str("\n## Honesty: PIT at the decision, counts per tenth of [0, 1]\n\n");
    header(
        &mut md,
        "policy",
        &(0..10)
            .map(|k| format!("{:.1}", k as f64 / 10.0))
            .collect::<Vec<_>>(),
    );
    for (p, counts) in &s.pit_histogram {
        let cells: Vec<String> = counts.iter().map(|c| c.to_string()).collect();
        let _ = writeln!(md, "| {p} | {} |", cells.join(" | "));
    }
    let nuisance: Vec<&String> = s
        .drivers
        .estimated
        .iter()
        .filter(|e| **e != s.parameter)
        .collect();
    for name in nuisance {
        let _ = write!(md, "\n## Honesty of `{name}` at the decision\n\n");
        header(
            &mut md,
            "metric",
            &policies.iter().map(|p| p.to_string()).collect::<Vec<_>>(),
        );
        for (metric, label) in [
            (
                format!("covers_truth_{name}_at_decision"),
                "interval covers truth",
            ),
            (
                format!("interval_width_{name}_at_decision"),
                "interval width",
            ),
        ] {
            let _ = writeln!(md, "| {label} | {} |", per_policy(&metric));
        }
    }
    if s.seeds.len() > 1 {
        md.push_str("\n## Per seed: does it hold in every seed?\n\n");
        let mut cols: Vec<String> = policies.iter().map(|p| p.to_string()).collect();
        let pairs: Vec<&String> = s
            .paired
            .keys()
            .filter(|k| k.starts_with("active") && k.contains("-vs-passive"))
            .collect();
        cols.extend(pairs.iter().map(|k| k.replace("-vs-", " − ")));
        header(&mut md, "metric, seed", &cols);
        for (key, label) in [
            ("decision_correct", "decision right"),
            (
                "covers_truth_at_decision",
                "interval covers truth at decision",
            ),
            ("interval_width_at_decision", "interval width at decision"),
            ("fit_flagged_at_decision", "fit alarm at decision"),
            (
                "covered_or_flagged_at_decision",
                "covered, or fit alarm by the decision",
            ),
            ("abs_error_map_at_decision", "\\|MAP − truth\\| at decision"),
        ] {
            for (seed, one) in &s.per_seed {
                let mut cells: Vec<String> = policies
                    .iter()
                    .map(|p| {
                        one.summary
                            .get(*p)
                            .and_then(|m| m.get(key))
                            .map_or("–".into(), |i| cell(i, 2, s.humans))
                    })
                    .collect();
                cells.extend(pairs.iter().map(|k| {
                    one.paired
                        .get(*k)
                        .and_then(|m| m.get(key))
                        .map_or("–".into(), |i| cell(i, 2, s.humans))
                }));
                let _ = writeln!(md, "| {label}, seed {seed} | {} |", cells.join(" | "));
            }
        }
    }
    // With several models, the posterior mass of each over time: how soon each
    // policy tells which kind of driver it is.
    if s.models.len() > 1 {
        for model in &s.models {
            over_time(
                &mut md,
                &format!("Mass on `{model}` over time"),
                &format!("model_{model}"),
            );
        }
        let model = &s.models[s.models.len() - 1];
        let rows: Vec<(String, String)> = keys
            .iter()
            .map(|key| (format!("model_{model}_at_{key}"), key.clone()))
            .collect();
        paired(
            &mut md,
            &format!("Paired differences of the mass on `{model}`, active − X"),
            "t (s)",
            &rows,
        );
    }
    let unit = match s.scenario {
        Scenario::Velocity => "true v0 (m/s)",
        Scenario::Headway => "true T (s)",
    };
    md.push_str("\n## Decision quality across the truth: accuracy / regret\n\n");
    header(
        &mut md,
        unit,
        &policies.iter().map(|p| p.to_string()).collect::<Vec<_>>(),
    );
    for b in &s.bins {
        let cells: Vec<String> = policies
            .iter()
            .map(|p| {
                b.policies.get(*p).map_or("–".into(), |c| {
                    let n_bin = c.accuracy.n;
                    format!(
                        "{} / {}",
                        cell(&c.accuracy, 2, n_bin),
                        cell(&c.regret, 2, n_bin)
                    )
                })
            })
            .collect();
        let n_bin = b.policies.values().next().map_or(0, |c| c.accuracy.n);
        let _ = writeln!(
            md,
            "| {}–{} (n {n_bin}) | {} |",
            b.lo,
            b.hi,
            cells.join(" | ")
        );
    }
    let errors: usize = s.runs.iter().map(|r| r.errors.len()).sum();
    let collisions = s.runs.iter().filter(|r| r.collision).count();
    let _ = writeln!(
        md,
        "\n{} runs, {collisions} with a collision, {errors} server errors.",
        s.runs.len()
    );
    md
}

fn curves_over_time(s: &Study, prefix: &str) -> Vec<BandCurve> {
    s.arms
        .iter()
        .map(|p| BandCurve {
            label: p.clone(),
            points: s
                .times
                .iter()
                .filter_map(|&t| {
                    let i = s
                        .summary
                        .get(p)?
                        .get(&format!("{prefix}_at_{}", time_key(t)))?;
                    Some((t, i.mean?, i.ci95))
                })
                .collect(),
        })
        .collect()
}

fn curves_by_bin(s: &Study, pick: impl Fn(&BinCell) -> Interval) -> Vec<BandCurve> {
    s.arms
        .iter()
        .map(|p| BandCurve {
            label: p.clone(),
            points: s
                .bins
                .iter()
                .filter_map(|b| {
                    let i = pick(b.policies.get(p)?);
                    Some((0.5 * (b.lo + b.hi), i.mean?, i.ci95))
                })
                .collect(),
        })
        .collect()
}

/// Writes `study.json`, `study.md` and the plots into `out`.
pub fn write(out: &Path, s: &Study, command: &str) -> Result<(), Error> {
    write_json(&out.join("study.json"), s)?;
    write_text(&out.join("study.md"), &markdown(s, command))?;
    let name = s.scenario.name();
    let (param, unit) = match s.scenario {
        Scenario::Velocity => ("v0", "m/s"),
        Scenario::Headway => ("T", "s"),
    };
    write_figure(
        &out.join("error_over_time.svg"),
        &band_chart(
            &format!("{name}: |MAP − truth| over time, mean and 95 % CI"),
            "time t (s)",
            &format!("|MAP − {param}| ({unit})"),
            &curves_over_time(s, "abs_error_map"),
        )?,
    )?;
    write_figure(
        &out.join("entropy_over_time.svg"),
        &band_chart(
            &format!("{name}: belief entropy over time, mean and 95 % CI"),
            "time t (s)",
            "entropy (nats)",
            &curves_over_time(s, "entropy"),
        )?,
    )?;
    let x = format!("true {param} ({unit}), bin centre");
    write_figure(
        &out.join("accuracy_by_bin.svg"),
        &band_chart(
            &format!("{name}: decision accuracy across the truth (Wilson 95 % CI)"),
            &x,
            "share of right decisions",
            &curves_by_bin(s, |c| c.accuracy),
        )?,
    )?;
    write_figure(
        &out.join("regret_by_bin.svg"),
        &band_chart(
            &format!("{name}: regret against the oracle across the truth (95 % CI)"),
            &x,
            match s.scenario {
                Scenario::Velocity => "regret: human speed lost (m/s)",
                Scenario::Headway => "regret: extra Σ|a|·dt (m/s)",
            },
            &curves_by_bin(s, |c| c.regret),
        )?,
    )?;
    Ok(())
}
