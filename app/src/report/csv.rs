//! The per-tick trajectory CSV, one row per executed step.
//! Written through `runtime::write_atomic`, as every report is, so that a run killed mid-write (or
//! a viewer polling the output directory) never sees a truncated file.

use std::borrow::Cow;
use std::fmt::Write as _;
use std::io;
use std::path::Path;

use runtime::write_atomic;

use planner::report::TickRecord;

/// Column names, in the order [`write_trajectory_csv`] writes the fields.
pub(crate) const HEADER: &str = "step,phase,px,py,pz,vx,vy,vz,ux,uy,uz,visited,tick_ms,binaries,status,warm_start_accepted,nodes";

/// Writes `ticks` as CSV to `path`, replacing any previous file atomically.
///
/// Vectors get 4 decimals (0.1 mm, 0.1 mm/s, 0.1 mN: below anything the planner resolves) and
/// `tick_ms` 3 decimals (microseconds), which keeps the file diffable between runs.
pub(crate) fn write_trajectory_csv(path: &Path, ticks: &[TickRecord]) -> io::Result<()> {
    let mut out = String::with_capacity(128 * (ticks.len() + 1));
    out.push_str(HEADER);
    out.push('\n');
    for t in ticks {
        let [px, py, pz] = t.position;
        let [vx, vy, vz] = t.velocity;
        let [ux, uy, uz] = t.control;
        // Writing into a String cannot fail, so the fmt::Result carries no information.
        let _ = writeln!(
            out,
            "{},{},{px:.4},{py:.4},{pz:.4},{vx:.4},{vy:.4},{vz:.4},{ux:.4},{uy:.4},{uz:.4},{},{:.3},{},{},{},{}",
            t.step,
            t.phase.as_str(),
            t.visited,
            t.tick_ms,
            t.binaries,
            field(&t.status),
            t.warm_start_accepted,
            t.nodes,
        );
    }
    write_atomic(path, out.as_bytes())
}

/// Quotes a free-text field only when it would otherwise break the row (RFC 4180), so the common
/// case (`optimal`, `search`) stays readable and trivially parseable.
fn field(s: &str) -> Cow<'_, str> {
    if s.contains([',', '"', '\n', '\r']) {
        Cow::Owned(format!("\"{}\"", s.replace('"', "\"\"")))
    } else {
        Cow::Borrowed(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use interfaces::Phase;
    use std::fs;

    fn record(step: usize, phase: Phase, status: &str) -> TickRecord {
        TickRecord {
            step,
            phase,
            position: [1.0 + step as f64, 2.5, 10.0],
            velocity: [0.1, -0.2, 0.0],
            control: [0.0, 0.0, 9.81],
            visited: step,
            tick_ms: 12.3456,
            binaries: 40,
            status: status.to_string(),
            warm_start_accepted: step > 0,
            nodes: 7,
        }
    }

    #[test]
    fn writes_header_and_one_row_per_tick() {
        let dir = std::env::temp_dir().join(format!("planner_csv_test_{}", std::process::id()));
        fs::create_dir_all(&dir).expect("create temp dir");
        let path = dir.join("trajectory.csv");
        let ticks = [record(0, Phase::Assessment, "optimal"), record(1, Phase::Search, "time_limited, gap 3%")];

        write_trajectory_csv(&path, &ticks).expect("write csv");
        let text = fs::read_to_string(&path).expect("read csv back");
        let lines: Vec<&str> = text.lines().collect();

        assert_eq!(lines[0], HEADER);
        assert_eq!(lines.len(), 1 + ticks.len());
        let first: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(first.len(), HEADER.split(',').count());
        assert_eq!(first[1], "assessment");
        let px: f64 = first[2].parse().expect("px parses");
        assert!((px - 1.0).abs() < 1e-12);
        assert_eq!(first[12], "12.346");
        assert!(lines[2].contains("\"time_limited, gap 3%\""));
        // No temporary left behind next to the result.
        let leftovers: Vec<_> = fs::read_dir(&dir)
            .expect("list temp dir")
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty());

        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn field_quotes_only_when_needed() {
        assert_eq!(field("optimal"), "optimal");
        assert_eq!(field("a,b"), "\"a,b\"");
        assert_eq!(field("say \"hi\""), "\"say \"\"hi\"\"\"");
    }
}
