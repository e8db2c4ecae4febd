//! Runs the paper's experiments against a server and writes what they showed:
//! per run CSV time series, `summary.json`, `summary.md` and SVG plots.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use coax_client::Client;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde::Serialize;
use tokio::runtime::Handle;

use crate::coax_robot::{Approach, CoaxRobot, Variant};
use crate::metrics::class_series;
use crate::output::{metrics_csv, trajectory_csv, write_figure, write_json, write_text};
use crate::paper::{
    paper_reference, Experiment, PaperConfig, RunEntry, RunRecord, EQUAL_START_SUFFIX,
};
use crate::plot::{
    belief_heatmap, class_metric_chart, estimate_chart, BeliefRun, ClassMetric, Curve, RunMarks,
};
use crate::run::run_with;

type Error = Box<dyn std::error::Error + Send + Sync>;

/// Runs one experiment with one approach.
pub fn run_one(
    client: &Client,
    runtime: &Handle,
    experiment: &Experiment,
    approach: Approach,
    progress: &ProgressBar,
) -> Result<RunRecord, Error> {
    run_one_with(
        client,
        runtime,
        experiment,
        approach,
        Variant::default(),
        progress,
    )
}

/// [`run_one`] with a [`Variant`] of the robot.
pub fn run_one_with(
    client: &Client,
    runtime: &Handle,
    experiment: &Experiment,
    approach: Approach,
    variant: Variant,
    progress: &ProgressBar,
) -> Result<RunRecord, Error> {
    let mut world = experiment.world.build()?;
    let mut robot = CoaxRobot::start_with(
        client.clone(),
        runtime.clone(),
        &experiment.session,
        approach,
        experiment.robot.clone(),
        experiment.world.human.idm.min_gap,
        variant,
    )?;
    // Built before `suspend`, which holds the bar's lock that `prefix` takes.
    let link = format!(
        "coax-sim: {}: {}/ui/#/sessions/{}",
        progress.prefix().trim(),
        client.base_url(),
        robot.session_id()
    );
    progress.suspend(|| eprintln!("{link}"));
    let steps = experiment.world.steps();
    progress.set_length(steps);
    let run = run_with(&mut world, &mut robot, steps, |_, _| progress.inc(1));
    progress.finish();
    let record = RunRecord {
        approach,
        beliefs: std::mem::take(&mut robot.beliefs),
        belief_trace: std::mem::take(&mut robot.belief_trace),
        decision: robot.decision().cloned(),
        plan_latency_ms: std::mem::take(&mut robot.plan_latency_ms),
        robot_gaps: std::mem::take(&mut robot.robot_gaps),
        errors: std::mem::take(&mut robot.errors),
        model_confident: robot.model_confident.take(),
        first_fit_alarm_s: robot.first_fit_alarm_s.take(),
        run,
    };
    robot.finish()?;
    Ok(record)
}

/// An equal-start run of `experiment` ([`crate::paper::EqualStart`]): the passive
/// robot's gathering, then a decision at `decide_at_s` from `bound`, the value
/// `source`'s own run decided from, and the same manoeuvre. Filed under `source`.
fn equal_start_run(
    client: &Client,
    runtime: &Handle,
    experiment: &Experiment,
    source: Approach,
    decide_at_s: f64,
    bound: f64,
    progress: &ProgressBar,
) -> Result<RunRecord, Error> {
    let variant = Variant {
        decide_at_s: Some(decide_at_s),
        decide_from: Some(bound),
        ..Variant::default()
    };
    let mut record = run_one_with(
        client,
        runtime,
        experiment,
        Approach::Passive,
        variant,
        progress,
    )?;
    record.approach = source;
    Ok(record)
}

/// One equal-start run to do: `source`'s decision (`bound`, taken at `sized_at_s`)
/// replayed at `decide_at_s` from the passive start.
struct EqualJob<'a> {
    name: String,
    experiment: &'a Experiment,
    source: Approach,
    decide_at_s: f64,
    bound: f64,
    sized_at_s: f64,
    bar: ProgressBar,
}

/// Runs `jobs` in parallel, one thread each.
fn run_parallel<J: Sync>(
    jobs: &[J],
    run: impl Fn(&J) -> Result<RunRecord, Error> + Sync,
) -> Vec<Result<RunRecord, Error>> {
    std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .iter()
            .map(|job| {
                let run = &run;
                scope.spawn(move || run(job))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err("a run panicked".into())))
            .collect()
    })
}

/// `summary.json`: per experiment, per approach.
#[derive(Debug, Serialize)]
pub struct Summary {
    pub experiments: BTreeMap<String, BTreeMap<String, RunEntry>>,
    /// The paper's figures ([`crate::paper::paper_reference`]), for comparison.
    pub paper: BTreeMap<&'static str, serde_json::Value>,
    /// Wall-clock time of the whole run, s.
    pub wall_s: f64,
}

/// Runs every experiment named in `only` (all when empty) with both approaches, in
/// parallel, then the equal-start runs of those that have them (after their
/// parent's two runs, whose decisions they need), and writes the outputs under
/// `out`.
pub fn run_paper(
    client: &Client,
    runtime: &Handle,
    config: &PaperConfig,
    only: &[String],
    out: &Path,
) -> Result<Summary, Error> {
    PaperConfig::check_only(only)?;
    let started = std::time::Instant::now();
    let bars = MultiProgress::new();
    let style = ProgressStyle::with_template("{prefix:>22} {bar:40} {pos}/{len} steps")
        .expect("a valid template");
    let chosen: Vec<(&str, &Experiment)> = config
        .experiments()
        .into_iter()
        .filter(|(name, _)| only.is_empty() || only.iter().any(|o| o == name))
        .collect();
    let jobs: Vec<(&str, &Experiment, Approach, ProgressBar)> = chosen
        .iter()
        .flat_map(|&(name, e)| {
            [Approach::Active, Approach::Passive].map(|a| {
                let bar = bars.add(ProgressBar::new(e.world.steps()));
                bar.set_style(style.clone());
                bar.set_prefix(format!("{name} {}", a.name()));
                (name, e, a, bar)
            })
        })
        .collect();
    let results = run_parallel(&jobs, |(_, e, a, bar)| run_one(client, runtime, e, *a, bar));

    let mut experiments: BTreeMap<String, BTreeMap<String, RunEntry>> = BTreeMap::new();
    let mut records: BTreeMap<String, Vec<RunRecord>> = BTreeMap::new();
    for ((name, e, a, _), result) in jobs.iter().zip(results) {
        let record = result.map_err(|err| format!("{name} {}: {err}", a.name()))?;
        let dir = out.join(name).join(a.name());
        write_run(&dir, &record)?;
        experiments
            .entry(name.to_string())
            .or_default()
            .insert(a.name().to_string(), RunEntry::new(e, name, &record));
        records.entry(name.to_string()).or_default().push(record);
    }

    // The equal-start runs: each approach's decision, from the passive start.
    let mut equal_jobs: Vec<EqualJob> = Vec::new();
    for &(parent, e) in &chosen {
        let Some(equal) = e.equal_start else {
            continue;
        };
        let name = format!("{parent}{EQUAL_START_SUFFIX}");
        for (approach, decision) in records[parent]
            .iter()
            .map(|r| (r.approach, r.decision.as_ref()))
        {
            let Some(d) = decision else {
                eprintln!(
                    "coax-sim: {name} {}: skipped, its run never decided",
                    approach.name()
                );
                continue;
            };
            let bar = bars.add(ProgressBar::new(e.world.steps()));
            bar.set_style(style.clone());
            bar.set_prefix(format!("{name} {}", approach.name()));
            equal_jobs.push(EqualJob {
                name: name.clone(),
                experiment: e,
                source: approach,
                decide_at_s: equal.decide_at_s,
                bound: d.bound,
                sized_at_s: d.t,
                bar,
            });
        }
    }
    let results = run_parallel(&equal_jobs, |j| {
        equal_start_run(
            client,
            runtime,
            j.experiment,
            j.source,
            j.decide_at_s,
            j.bound,
            &j.bar,
        )
    });
    for (j, result) in equal_jobs.iter().zip(results) {
        let record = result.map_err(|err| format!("{} {}: {err}", j.name, j.source.name()))?;
        write_run(&out.join(&j.name).join(j.source.name()), &record)?;
        let mut entry = RunEntry::new(j.experiment, &j.name, &record);
        entry.sized_at_s = Some(j.sized_at_s);
        experiments
            .entry(j.name.clone())
            .or_default()
            .insert(j.source.name().to_string(), entry);
        records.entry(j.name.clone()).or_default().push(record);
    }
    for (name, runs) in &records {
        let e = config
            .experiment(name)
            .ok_or_else(|| format!("{name}: no such experiment"))?;
        write_plots(&out.join(name), name, e, runs)?;
    }
    let summary = Summary {
        experiments,
        paper: paper_reference(),
        wall_s: started.elapsed().as_secs_f64(),
    };
    write_json(&out.join("summary.json"), &summary)?;
    write_text(&out.join("summary.md"), &summary_markdown(&summary))?;
    Ok(summary)
}

fn write_run(dir: &Path, record: &RunRecord) -> Result<(), Error> {
    let series = &record.run.series;
    write_text(&dir.join("trajectory.csv"), &trajectory_csv(series))?;
    write_text(
        &dir.join("metrics.csv"),
        &metrics_csv(&class_series(series)),
    )?;
    let mut beliefs = String::from("t,entropy,map,mean,belief...\n");
    for b in &record.beliefs {
        let _ = write!(beliefs, "{},{},{},{}", b.t, b.entropy, b.map, b.mean);
        for p in &b.belief {
            let _ = write!(beliefs, ",{p}");
        }
        beliefs.push('\n');
    }
    write_text(&dir.join("beliefs.csv"), &beliefs)?;
    Ok(())
}

fn write_plots(dir: &Path, name: &str, e: &Experiment, records: &[RunRecord]) -> Result<(), Error> {
    let p = &e.session.parameters[0];
    let grid: Vec<f64> = (0..p.count)
        .map(|k| p.min + k as f64 * (p.max - p.min) / (p.count.max(2) - 1) as f64)
        .collect();
    let label = format!(
        "{} ({})",
        serde_json::to_value(p.name)?.as_str().unwrap_or(""),
        e.unit
    );
    // Each run's probing phases and decision, marked on every chart over time.
    let marks: Vec<RunMarks> = records
        .iter()
        .map(|r| {
            let modes: Vec<(f64, Option<&str>)> = r
                .run
                .series
                .samples
                .iter()
                .map(|s| (s.t, s.notes.mode.as_deref()))
                .collect();
            RunMarks::new(r.approach.name(), &modes, r.decision.as_ref().map(|d| d.t))
        })
        .collect();
    let runs: Vec<BeliefRun> = records
        .iter()
        .map(|r| BeliefRun {
            label: r.approach.name().to_string(),
            snapshots: r.belief_trace.clone(),
        })
        .collect();
    write_figure(
        &dir.join("belief_heatmap.svg"),
        &belief_heatmap(
            &format!("{name}: belief over time"),
            &label,
            &grid,
            Some(e.truth()),
            &runs,
            &marks,
        )?,
    )?;
    let curves = |f: fn(&crate::metrics::Notes) -> Option<f64>| -> Vec<Curve> {
        records
            .iter()
            .map(|r| Curve {
                label: r.approach.name().to_string(),
                points: r
                    .run
                    .series
                    .samples
                    .iter()
                    .filter_map(|s| f(&s.notes).map(|y| (s.t, y)))
                    .collect(),
            })
            .collect()
    };
    write_figure(
        &dir.join("estimate.svg"),
        &estimate_chart(
            &format!("{name}: MAP estimate"),
            &label,
            Some(e.truth()),
            &curves(|n| n.map),
            &marks,
        )?,
    )?;
    // Several families: each family's posterior over time, active beside passive.
    let families: Vec<String> = records
        .first()
        .and_then(|r| r.beliefs.first())
        .map(|b| b.models.keys().cloned().collect())
        .unwrap_or_default();
    if families.len() > 1 {
        let model_curves: Vec<Curve> = records
            .iter()
            .flat_map(|r| {
                families.iter().map(move |f| Curve {
                    label: format!("{} P({f})", r.approach.name()),
                    points: r.beliefs.iter().map(|b| (b.t, b.models[f])).collect(),
                })
            })
            .collect();
        write_figure(
            &dir.join("models.svg"),
            &estimate_chart(
                &format!("{name}: posterior of each model family"),
                "posterior mass",
                None,
                &model_curves,
                &marks,
            )?,
        )?;
    }
    write_figure(
        &dir.join("entropy.svg"),
        &estimate_chart(
            &format!("{name}: belief entropy"),
            "entropy (nats)",
            None,
            &curves(|n| n.entropy),
            &marks,
        )?,
    )?;
    let classes: Vec<(&str, Vec<_>)> = records
        .iter()
        .map(|r| (r.approach.name(), class_series(&r.run.series)))
        .collect();
    let by_run: Vec<(&str, &[_])> = classes.iter().map(|(n, c)| (*n, c.as_slice())).collect();
    for (file, metric, title) in [
        (
            "velocity_deviation.svg",
            ClassMetric::VelocityDeviation,
            "velocity deviation",
        ),
        (
            "cumulative_control.svg",
            ClassMetric::CumulativeControl,
            "cumulative absolute control",
        ),
    ] {
        write_figure(
            &dir.join(file),
            &class_metric_chart(&format!("{name}: {title}"), metric, &by_run, &marks)?,
        )?;
    }
    Ok(())
}

fn fmt(x: Option<f64>, digits: usize) -> String {
    x.filter(|x| x.is_finite())
        .map_or("–".to_string(), |x| format!("{x:.digits$}"))
}

/// `summary.md`: our figures beside the paper's.
pub fn summary_markdown(summary: &Summary) -> String {
    let mut md = String::from("# Coax reproduction of the paper's case studies\n\n");
    let _ = writeln!(md, "Wall-clock time: {:.1} s.\n", summary.wall_s);
    let paper_estimates: BTreeMap<&str, (f64, f64)> = [
        ("velocity", (23.56, 19.86)),
        ("headway_paper", (48.27, 108.62)),
    ]
    .into_iter()
    .collect();
    md.push_str("| experiment | approach | MAP at the paper's time | paper's estimate | final MAP | truth | entropy at manoeuvre (nats) | control robot / human / background (m/s) | of which after the decision | merged | velocity gain % | target gap (m) | gap opened (m) | collisions | plan p50 / p99 (ms) |\n");
    md.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    // Equal-start runs have a table of their own: their belief columns would be the
    // passive-gathering session's, not the approach's.
    let is_equal = |name: &str| name.ends_with(crate::paper::EQUAL_START_SUFFIX);
    let originals = || summary.experiments.iter().filter(|(n, _)| !is_equal(n));
    for (name, runs) in originals() {
        for (approach, r) in runs {
            let paper =
                paper_estimates.get(name.as_str()).map(
                    |(a, p)| {
                        if approach == "active" {
                            *a
                        } else {
                            *p
                        }
                    },
                );
            let c = &r.cumulative_control;
            // A run that never planned has no latency (passive runs before the
            // manoeuvre): "–", not 0.
            let latency = if r.plan_latency_ms.count == 0 {
                "–".to_string()
            } else {
                format!(
                    "{:.1} / {:.1}",
                    r.plan_latency_ms.p50, r.plan_latency_ms.p99
                )
            };
            let _ = writeln!(
                md,
                "| {name} | {approach} | {} (at {:.0} s) | {} | {} (at {:.0} s) | {} | {} | {:.2} / {:.2} / {:.2} | {} | {} | {} | {} | {} | {} | {} |",
                fmt(r.estimate_at_paper_time, 2),
                r.paper_time_s,
                fmt(paper, 2),
                fmt(Some(r.estimate), 2),
                r.estimate_at_s,
                fmt(Some(r.truth), 2),
                fmt(r.entropy_at_manoeuvre, 2),
                c.robot,
                c.human,
                c.background,
                r.cumulative_control_manoeuvre.map_or("–".to_string(), |m| format!(
                    "{:.2} / {:.2} / {:.2}",
                    m.robot, m.human, m.background
                )),
                if r.merged { "yes" } else { "no" },
                fmt(r.velocity_gain_pct, 1),
                fmt(r.decision.as_ref().and_then(|d| d.gap_target_m), 1),
                fmt(r.gap_opened_m, 1),
                r.collisions,
                latency,
            );
        }
    }
    md.push_str("\n| experiment | approach | robot speed min / max (m/s) | model posterior at the decision | first family at ≥ 0.9 | model posterior at the end |\n");
    md.push_str("|---|---|---|---|---|---|\n");
    let masses = |m: &BTreeMap<String, f64>| {
        m.iter()
            .map(|(k, v)| format!("{k} {v:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (name, runs) in originals() {
        for (approach, r) in runs {
            let _ = writeln!(
                md,
                "| {name} | {approach} | {:.2} / {:.2} | {} | {} | {} |",
                r.robot_speed.min,
                r.robot_speed.max,
                r.models_at_decision
                    .as_ref()
                    .map_or("–".to_string(), &masses),
                r.model_confident
                    .as_ref()
                    .map_or("–".to_string(), |m| format!(
                        "{} at {:.1} s",
                        m.model, m.t
                    )),
                masses(&r.models),
            );
        }
    }
    let equal: Vec<_> = summary
        .experiments
        .iter()
        .filter(|(n, _)| is_equal(n))
        .collect();
    if !equal.is_empty() {
        md.push_str("\nEqual start: both robots gather as the passive one (hold the cruise speed) and decide at the same time, from the same world; each sizes its gap from the value the approach's own run decided from (`active`, `passive`: whose estimate).\n\n");
        md.push_str("| experiment | approach | its decision (s) | decided at (s) | bound | target gap (m) | human − robot x (m) / human v (m/s) at the decision | gap opened (m) | control after the decision robot / human / background (m/s) | merged (s) | collisions | robot speed min / max (m/s) |\n");
        md.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for (name, runs) in equal {
            for (approach, r) in runs {
                let d = r.decision.as_ref();
                let _ = writeln!(
                    md,
                    "| {name} | {approach} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} / {:.2} |",
                    fmt(r.sized_at_s, 1),
                    fmt(d.map(|d| d.t), 1),
                    fmt(d.map(|d| d.bound), 2),
                    fmt(d.and_then(|d| d.gap_target_m), 1),
                    r.at_decision.map_or("–".to_string(), |s| format!(
                        "{:.2} / {:.2}",
                        s.human.x - s.robot.x,
                        s.human.v
                    )),
                    fmt(r.gap_opened_m, 1),
                    r.cumulative_control_manoeuvre.map_or("–".to_string(), |m| format!(
                        "{:.2} / {:.2} / {:.2}",
                        m.robot, m.human, m.background
                    )),
                    if r.merged {
                        fmt(r.merge_time_s, 1)
                    } else {
                        "no".to_string()
                    },
                    r.collisions,
                    r.robot_speed.min,
                    r.robot_speed.max,
                );
            }
        }
    }
    md.push_str("\nThe paper: scenario 1 — active 23.56 m/s, passive 19.86 m/s at 50 s, +20.04 % human velocity, ≈15.68 m/s background control; scenario 2 — active 48.27 m, passive 108.62 m at 70 s, control reduced by 40.36 % (robot), 14.33 % (human), 37.66 % (background).\n");
    for (name, runs) in &summary.experiments {
        if let (Some(a), Some(p)) = (runs.get("active"), runs.get("passive")) {
            // Change of the active run's control against the passive one's, %, signed
            // so that an increase reads as one (+) and a reduction as one (−); none
            // where the passive run spent (almost) nothing.
            let change =
                |x: f64, y: f64| (y > 1e-6).then(|| format!("{:+.1} %", 100.0 * (x - y) / y));
            let pct = |x: f64, y: f64| change(x, y).unwrap_or_else(|| "–".to_string());
            let line = |what: &str,
                        x: &crate::paper::ControlTotals,
                        y: &crate::paper::ControlTotals| {
                format!(
                    "\n{name}: cumulative control {what}, active against passive (+ = active spends more) — robot {}, human {}, background {}.\n",
                    pct(x.robot, y.robot),
                    pct(x.human, y.human),
                    pct(x.background, y.background),
                )
            };
            md.push_str(&line(
                "(whole run)",
                &a.cumulative_control,
                &p.cumulative_control,
            ));
            if let (Some(x), Some(y)) = (
                &a.cumulative_control_manoeuvre,
                &p.cumulative_control_manoeuvre,
            ) {
                md.push_str(&line("(after the decision)", x, y));
            }
        }
    }
    md
}
