//! The camera coverage (`world::coverage`, the summary's `coverage`) of a flown path read back
//! from a run's `trajectory.csv`, so runs of any build can be measured the same way.
//!
//! `cargo run --release -p planner --example camera_coverage -- SCENARIO.toml OUT/trajectory.csv`

use std::path::Path;
use std::process::ExitCode;

use planner::mission::summary::{flown_camera_coverage, FlownPath};
use world::scenario::Scenario;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario, csv] = args.as_slice() else {
        eprintln!("usage: camera_coverage SCENARIO.toml TRAJECTORY.csv");
        return ExitCode::from(2);
    };
    let scn = match Scenario::load(Path::new(scenario)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let text = match std::fs::read_to_string(csv) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {csv}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut path = FlownPath { dt: scn.agent.dt, start: scn.agent.start, ..Default::default() };
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let p: Option<Vec<f64>> = f.get(2..5).map(|v| v.iter().filter_map(|x| x.parse().ok()).collect());
        match p {
            Some(p) if p.len() == 3 => {
                path.positions.push([p[0], p[1], p[2]]);
                path.search.push(f[1] == "search");
            }
            _ => {
                eprintln!("error: {csv}: bad row {line:?}");
                return ExitCode::FAILURE;
            }
        }
    }
    let t0 = std::time::Instant::now();
    let c = flown_camera_coverage(&scn, &path);
    let coverage_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t0 = std::time::Instant::now();
    let (cuboids, adjusted) = world::model::cuboids::visible_cuboids(&scn, scn.search.cuboid_mode);
    let cuboids_ms = t0.elapsed().as_secs_f64() * 1e3;
    eprintln!(
        "camera coverage {coverage_ms:.0} ms ({} samples); visible_cuboids {cuboids_ms:.0} ms ({} cuboids, {} adjusted)",
        c.samples,
        cuboids.len(),
        adjusted.len()
    );
    println!(
        "steps {} coverage {:.4} imageable {:.4} occluded {:.4}",
        path.positions.len(),
        c.fraction,
        c.imageable_fraction,
        c.occluded_fraction
    );
    for f in &c.per_face {
        println!("  object[{}] {}: imaged {:.4}, occluded {:.1} m^2", f.object, f.face, f.fraction, f.occluded_m2);
    }
    ExitCode::SUCCESS
}
