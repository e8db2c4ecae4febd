//! Resident memory and CPU time of a process, read from `/proc/<pid>` (Linux), and
//! the machine's load average. The server's `/metrics` has no process series, so a
//! server's numbers come from its pid, or from the pids of every process of a
//! deployment (replicas, store, balancer) summed.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// `/proc`'s clock ticks per second (`USER_HZ`, fixed at 100 in Linux's ABI).
const TICKS_PER_S: f64 = 100.0;

/// One reading of a process.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub at: Instant,
    /// Resident set size, bytes.
    pub rss: u64,
    /// User + system CPU time, s.
    pub cpu_s: f64,
    /// The machine's CPU time (all states) and the part of it stolen by the host
    /// (`/proc/stat`), ticks; `None` where it cannot be read.
    pub machine: Option<(u64, u64)>,
}

/// Reads `pid` now; `None` when it is gone or `/proc` is not there.
pub fn sample(pid: u32) -> Option<Sample> {
    let at = Instant::now();
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the parenthesised command name, which may itself hold spaces:
    // state is field 3, utime 14 and stime 15 (proc(5)).
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let rss_kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(Sample {
        at,
        rss: rss_kb * 1024,
        cpu_s: (utime + stime) / TICKS_PER_S,
        machine: machine_ticks(),
    })
}

/// `(total, steal)` of the first line of `/proc/stat` (`cpu user nice system idle
/// iowait irq softirq steal …`), ticks summed over the CPUs.
fn machine_ticks() -> Option<(u64, u64)> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let line = stat.lines().next()?.strip_prefix("cpu ")?;
    let ticks: Vec<u64> = line
        .split_whitespace()
        .take(8)
        .map(|t| t.parse().ok())
        .collect::<Option<_>>()?;
    Some((ticks.iter().sum(), *ticks.get(7)?))
}

/// The share of the machine's CPU time that the host stole (a VM's `st`) over the
/// window `[from, to]` of `samples`: what the vCPUs lost to neighbours while the
/// load ran, so that runs on a noisy shared host can be told apart.
pub fn steal_share(samples: &[Sample], from: Instant, to: Instant) -> Option<f64> {
    let first = samples.iter().find(|s| s.at >= from)?.machine?;
    let last = samples.iter().rev().find(|s| s.at <= to)?.machine?;
    let total = last.0.checked_sub(first.0)?;
    (total > 0).then(|| last.1.saturating_sub(first.1) as f64 / total as f64)
}

/// The 1-, 5- and 15-minute load averages.
pub fn load_average() -> Option<[f64; 3]> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut it = text.split_whitespace().map(|f| f.parse::<f64>().ok());
    Some([it.next()??, it.next()??, it.next()??])
}

/// Reads every one of `pids` now and sums them (resident sets and CPU times add up:
/// the deployment's footprint); `None` when any is gone, so that a sum never
/// silently drops a process.
pub fn sample_all(pids: &[u32]) -> Option<Sample> {
    let samples = pids
        .iter()
        .map(|&p| sample(p))
        .collect::<Option<Vec<_>>>()?;
    combine(&samples)
}

/// One reading that stands for several taken together: resident sets and CPU times
/// summed, the time and machine counters of the last.
fn combine(samples: &[Sample]) -> Option<Sample> {
    let last = samples.last()?;
    Some(Sample {
        at: last.at,
        rss: samples.iter().map(|s| s.rss).sum(),
        cpu_s: samples.iter().map(|s| s.cpu_s).sum(),
        machine: last.machine,
    })
}

/// Samples processes (summed) every `every` on a thread of its own until stopped.
pub struct Sampler {
    samples: Arc<Mutex<Vec<Sample>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Sampler {
    pub fn start(pids: Vec<u32>, every: Duration) -> Self {
        let samples = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (samples, stop) = (Arc::clone(&samples), Arc::clone(&stop));
            std::thread::Builder::new()
                .name("proc-sampler".into())
                .spawn(move || {
                    while !stop.load(Ordering::Relaxed) {
                        if let Some(s) = sample_all(&pids) {
                            samples.lock().expect("no panics while held").push(s);
                        }
                        std::thread::sleep(every);
                    }
                })
                .expect("can spawn a thread")
        };
        Self {
            samples,
            stop,
            thread: Some(thread),
        }
    }

    /// Stops sampling and returns the readings, oldest first.
    pub fn finish(mut self) -> Vec<Sample> {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        std::mem::take(&mut *self.samples.lock().expect("no panics while held"))
    }
}

/// A process's numbers over a window (or the sum of several processes').
#[derive(Debug, Clone, serde::Serialize)]
pub struct ProcessSummary {
    /// The first (or only) process.
    pub pid: u32,
    /// Every process summed (one for a single server).
    pub pids: Vec<u32>,
    /// Largest resident set seen over the run, MiB.
    pub rss_peak_mib: f64,
    /// Resident set at the end of the window (every session still live), MiB.
    pub rss_end_of_window_mib: f64,
    /// CPU used over the window, in cores (1.0 = one core busy all the time).
    pub cpu_cores: f64,
}

/// Summarises `samples` over the window `[from, to]`.
pub fn summarise(
    pids: &[u32],
    samples: &[Sample],
    from: Instant,
    to: Instant,
) -> Option<ProcessSummary> {
    let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
    let peak = samples.iter().map(|s| s.rss).max()?;
    let first = samples.iter().find(|s| s.at >= from).or(samples.first())?;
    let last = samples
        .iter()
        .rev()
        .find(|s| s.at <= to)
        .or(samples.last())?;
    let wall = last.at.saturating_duration_since(first.at).as_secs_f64();
    Some(ProcessSummary {
        pid: *pids.first()?,
        pids: pids.to_vec(),
        rss_peak_mib: mib(peak),
        rss_end_of_window_mib: mib(last.rss),
        cpu_cores: if wall > 0.0 {
            (last.cpu_s - first.cpu_s) / wall
        } else {
            0.0
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_can_be_read_and_summarised() {
        let pid = std::process::id();
        let a = sample(pid).expect("/proc is there on Linux");
        let busy = Instant::now();
        let mut x = 0u64;
        while busy.elapsed() < Duration::from_millis(200) {
            x = x.wrapping_mul(31).wrapping_add(1);
        }
        std::hint::black_box(x);
        let b = sample(pid).unwrap();
        assert!(a.rss > 0);
        let s = summarise(&[pid], &[a, b], a.at, b.at).unwrap();
        assert!(s.cpu_cores > 0.0 && s.cpu_cores < 4.0, "{s:?}");
        assert!(load_average().is_some());
        let steal = steal_share(&[a, b], a.at, b.at).expect("/proc/stat is there");
        assert!((0.0..=1.0).contains(&steal), "{steal}");
    }

    #[test]
    fn several_processes_are_read_as_their_sum() {
        let pid = std::process::id();
        let at = Instant::now();
        let one = |rss, cpu_s| Sample {
            at,
            rss,
            cpu_s,
            machine: None,
        };
        let sum = combine(&[one(10, 1.5), one(32, 0.25)]).unwrap();
        assert_eq!((sum.rss, sum.cpu_s), (42, 1.75));
        assert!(combine(&[]).is_none());
        // Live: this process counted twice is twice its resident set. Other test
        // threads allocate meanwhile, so each of the two reads is bracketed by a
        // reading just before and one just after (give or take 5 %).
        let before = sample(pid).unwrap().rss as f64;
        let twice = sample_all(&[pid, pid]).unwrap().rss as f64;
        let after = sample(pid).unwrap().rss as f64;
        let (low, high) = (before.min(after), before.max(after));
        assert!(
            (2.0 * low * 0.95..=2.0 * high * 1.05).contains(&twice),
            "{before} {twice} {after}"
        );
        // A process that is gone makes the whole reading absent.
        assert!(sample_all(&[pid, u32::MAX]).is_none());
        let s = summarise(&[pid, pid], &[sum, sum], at, at).unwrap();
        assert_eq!((s.pid, s.pids), (pid, vec![pid, pid]));
    }
}
