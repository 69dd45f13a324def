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
pub fn write_file(path: &std::path::Path, text: &str) -> std::io::Result<()> {
    runtime::write_atomic(path, text.as_bytes())
}

/// Writes `value` as pretty JSON to `path` (atomically) and says where; on failure prints the
/// error and returns the exit code to leave with.
pub fn write_json_or_fail(path: &std::path::Path, value: &impl serde::Serialize) -> Result<(), std::process::ExitCode> {
    let text = serde_json::to_string_pretty(value).expect("benchmark results serialise") + "\n";
    match write_file(path, &text) {
        Ok(()) => {
            eprintln!("[out] {}", path.display());
            Ok(())
        }
        Err(e) => {
            eprintln!("error: {}: cannot write: {e}", path.display());
            Err(std::process::ExitCode::FAILURE)
        }
    }
}
