//! The process series of `/metrics`, under the names every Prometheus client uses
//! (`process_cpu_seconds_total`, `process_resident_memory_bytes`,
//! `process_open_fds`, `process_max_fds`, `process_threads`), read from `/proc`
//! with the `procfs` crate at each scrape, so nothing runs between scrapes. On a
//! system without `/proc` (not Linux) they are absent; a read that fails leaves
//! its series out of that scrape (and logs why) rather than failing the scrape.

use prometheus_client::collector::Collector;
use prometheus_client::encoding::{DescriptorEncoder, EncodeMetric};
use prometheus_client::metrics::counter::ConstCounter;
use prometheus_client::metrics::gauge::ConstGauge;
use prometheus_client::registry::Unit;

/// Why a scrape has no process series.
#[derive(Debug)]
pub(crate) enum SampleError {
    /// `/proc` could not be read.
    #[cfg(target_os = "linux")]
    Proc(procfs::ProcError),
    /// Not Linux: there is no `/proc`.
    #[cfg(not(target_os = "linux"))]
    NoProc,
}

impl std::fmt::Display for SampleError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            #[cfg(target_os = "linux")]
            Self::Proc(e) => e.fmt(f),
            #[cfg(not(target_os = "linux"))]
            Self::NoProc => {
                f.write_str("process metrics are read from /proc, which only Linux has")
            }
        }
    }
}

impl std::error::Error for SampleError {}

#[cfg(target_os = "linux")]
impl From<procfs::ProcError> for SampleError {
    fn from(e: procfs::ProcError) -> Self {
        Self::Proc(e)
    }
}

/// What one scrape reads of this process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ProcessSample {
    /// User and system CPU time, s.
    pub cpu_seconds: f64,
    pub resident_bytes: u64,
    pub open_fds: u64,
    /// The soft open-files limit (`None`: unlimited).
    pub max_fds: Option<u64>,
    pub threads: u64,
}

impl ProcessSample {
    /// This process, now.
    #[cfg(target_os = "linux")]
    pub(crate) fn read() -> Result<Self, SampleError> {
        use procfs::process::{LimitValue, Process};
        let me = Process::myself()?;
        let stat = me.stat()?;
        let ticks = procfs::ticks_per_second().max(1) as f64;
        let max_fds = match me.limits()?.max_open_files.soft_limit {
            LimitValue::Value(n) => Some(n),
            LimitValue::Unlimited => None,
        };
        Ok(Self {
            cpu_seconds: (stat.utime + stat.stime) as f64 / ticks,
            resident_bytes: stat.rss.saturating_mul(procfs::page_size()),
            open_fds: me.fd_count()? as u64,
            max_fds,
            threads: u64::try_from(stat.num_threads).unwrap_or(0),
        })
    }

    #[cfg(not(target_os = "linux"))]
    pub(crate) fn read() -> Result<Self, SampleError> {
        Err(SampleError::NoProc)
    }
}

/// The collector registered with the server's registry.
#[derive(Debug, Default)]
pub(crate) struct ProcessCollector;

fn gauge(
    encoder: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    unit: Option<&Unit>,
    value: u64,
) -> Result<(), std::fmt::Error> {
    let gauge = ConstGauge::new(i64::try_from(value).unwrap_or(i64::MAX));
    let metric = encoder.encode_descriptor(name, help, unit, gauge.metric_type())?;
    gauge.encode(metric)
}

impl Collector for ProcessCollector {
    fn encode(&self, mut encoder: DescriptorEncoder) -> Result<(), std::fmt::Error> {
        let sample = match ProcessSample::read() {
            Ok(sample) => sample,
            Err(e) => {
                tracing::debug!(error = %e, "no process metrics");
                return Ok(());
            }
        };
        let cpu = ConstCounter::new(sample.cpu_seconds);
        let metric = encoder.encode_descriptor(
            "process_cpu",
            "User and system CPU time spent.",
            Some(&Unit::Seconds),
            cpu.metric_type(),
        )?;
        cpu.encode(metric)?;
        gauge(
            &mut encoder,
            "process_resident_memory",
            "Resident memory size.",
            Some(&Unit::Bytes),
            sample.resident_bytes,
        )?;
        gauge(
            &mut encoder,
            "process_open_fds",
            "Open file descriptors.",
            None,
            sample.open_fds,
        )?;
        if let Some(max) = sample.max_fds {
            gauge(
                &mut encoder,
                "process_max_fds",
                "The soft limit of open file descriptors.",
                None,
                max,
            )?;
        }
        gauge(
            &mut encoder,
            "process_threads",
            "OS threads of the process.",
            None,
            sample.threads,
        )
    }
}
