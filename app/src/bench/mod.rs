//! Benchmarks (`planner bench ...`): each prints a markdown table and can write JSON.
//!
//! Timing goals are met here, not in unit tests: the numbers come from real closed-loop runs with
//! real HiGHS solves, side by side in one run so that ratios compare like with like.

pub mod cli;
pub mod ipc;
pub mod p1;
pub mod p2;
pub mod procs;
pub mod scale;
pub mod soak;

pub use runtime::Quantiles;

/// The default before footprint credit, sweep guidance and the tick budget, to compare against: `V(n)` by a position inside the cuboid, `x*`
/// the centroid of the nearest, no tick budget (`--credit cuboid --no-sweep --visit-order nearest
/// --tick-budget-ms 0`).
pub(crate) fn old_default() -> planner::mission::PlannerOptions {
    planner::mission::PlannerOptions {
        credit: planner::mission::credit::Credit::Cuboid,
        sweep: false,
        visit_order: planner::search::VisitOrder::Nearest,
        tick_budget_ms: None,
        ..Default::default()
    }
}

/// A small deterministic generator (SplitMix64) so seeded benchmarks need no extra crate.
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Writes `text` to `path` atomically, creating its directory.
pub(crate) fn write_file(path: &std::path::Path, text: &str) -> std::io::Result<()> {
    runtime::write_atomic(path, text.as_bytes())
}

/// Why a benchmark did not run, or ran and could not write its result.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A bad flag (exit status 2).
    #[error("{0} (planner bench --help lists the flags)")]
    Usage(String),
    /// A scenario that cannot be used (exit status 2).
    #[error(transparent)]
    Scenario(#[from] world::scenario::ScenarioError),
    #[error("{path}: cannot write: {source}")]
    Write {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A process's report could not be read after its run.
    #[error(transparent)]
    Report(#[from] runtime::run_report::ReportError),
    /// A file of the benchmark (a generated world) could not be written.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The benchmark's processes could not be started, placed or watched.
    #[error("{0}")]
    Run(String),
}

impl From<String> for BenchError {
    fn from(e: String) -> Self {
        BenchError::Run(e)
    }
}

impl From<&str> for BenchError {
    fn from(e: &str) -> Self {
        BenchError::Run(e.to_string())
    }
}

impl BenchError {
    /// 2 for bad input (as clap's own usage errors), 1 for a run that failed.
    pub(crate) fn exit_code(&self) -> std::process::ExitCode {
        match self {
            BenchError::Usage(_) | BenchError::Scenario(_) => std::process::ExitCode::from(2),
            _ => std::process::ExitCode::FAILURE,
        }
    }
}

/// Writes `text` to `path` (atomically) and says where.
pub(crate) fn write_output(path: &std::path::Path, text: &str) -> Result<(), BenchError> {
    write_file(path, text).map_err(|source| BenchError::Write { path: path.to_path_buf(), source })?;
    eprintln!("[out] {}", path.display());
    Ok(())
}

/// Writes `value` as pretty JSON to `path` (atomically) and says where.
pub fn write_json(path: &std::path::Path, value: &impl serde::Serialize) -> Result<(), BenchError> {
    write_output(path, &(serde_json::to_string_pretty(value).expect("benchmark results serialise") + "\n"))
}
