//! Random worlds (`planner gen-world`): objects of interest and obstacles placed at random, as a
//! scenario file. Obstacles may cover search cuboids on purpose: the planner must then report
//! those cuboids as unreachable with a reason instead of failing.

use crate::bench::SplitMix64;
use world::model::geometry::{Aabb, Vec3};
use world::scenario::{
    AgentConfig, AssessmentConfig, BoundsConfig, CameraConfig, CuboidMode, Face, ObjectConfig, ObstacleConfig, ScenarioFile, SearchConfig,
};

/// Size of the generated surveillance area [m].
pub(crate) const AREA: [f64; 3] = [500.0, 500.0, 150.0];

/// A scenario TOML with `objects` objects of interest and `obstacles` obstacles, from `seed`.
pub fn generate(seed: u64, objects: usize, obstacles: usize) -> String {
    generate_world(seed, objects, obstacles, false)
}

/// As [`generate`]; with `assessment`, also an `[assessment]` whose waypoints (one per object,
/// low, beside it) are placed where the straight line from the start crosses the most obstacles,
/// so that an obstacle-blind P1 would fly through them.
pub(crate) fn generate_world(seed: u64, objects: usize, obstacles: usize, assessment: bool) -> String {
    generate_world_in(seed, objects, obstacles, assessment, AREA)
}

/// As [`generate_world`], in an area of `area` [m] (x, y, z) from the origin instead of [`AREA`]
/// (`bench scale` uses 900 x 900 x 150 m).
pub(crate) fn generate_world_in(seed: u64, objects: usize, obstacles: usize, assessment: bool, area: [f64; 3]) -> String {
    let mut rng = SplitMix64(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0x5eed);
    let faces_all = [Face::MinusX, Face::PlusX, Face::MinusY, Face::PlusY, Face::PlusZ];
    let mut placed: Vec<Aabb> = Vec::new(); // search regions of the objects placed so far
    let mut objs = Vec::new();
    for _ in 0..objects {
        for _attempt in 0..200 {
            let size = [rng.uniform(20.0, 50.0), rng.uniform(20.0, 50.0), rng.uniform(15.0, 50.0)];
            // One or two cells per face side: r(d) = 1.155 d between about half and all of the size.
            let distance = rng.uniform(0.45, 0.9) * size[0].max(size[1]);
            let reach = distance + 8.0;
            let min = [rng.uniform(reach, area[0] - reach - size[0]), rng.uniform(reach, area[1] - reach - size[1]), 0.0];
            let b = Aabb::new(min, [min[0] + size[0], min[1] + size[1], size[2]]);
            let region = b.inflated(reach);
            if b.max[2] + reach > area[2] || placed.iter().any(|p| p.intersects(&region)) {
                continue;
            }
            let mut faces: Vec<Face> = faces_all.iter().copied().filter(|_| rng.uniform(0.0, 1.0) < 0.5).collect();
            if faces.is_empty() {
                faces.push(faces_all[(rng.next_u64() % 4) as usize]);
            }
            placed.push(region);
            objs.push((b, distance, faces));
            break;
        }
    }
    let mut obs: Vec<Aabb> = Vec::new();
    let start;
    loop {
        let p = [rng.uniform(10.0, area[0] - 10.0), rng.uniform(10.0, area[1] - 10.0), rng.uniform(5.0, 20.0)];
        if !objs.iter().any(|(b, _, _)| b.inflated(5.0).contains(&p, 0.0)) {
            start = p;
            break;
        }
    }
    for _ in 0..obstacles {
        for _attempt in 0..200 {
            let size = [rng.uniform(8.0, 60.0), rng.uniform(8.0, 60.0), rng.uniform(10.0, 90.0)];
            let min = [rng.uniform(0.0, area[0] - size[0]), rng.uniform(0.0, area[1] - size[1]), 0.0];
            let b = Aabb::new(min, [min[0] + size[0], min[1] + size[1], size[2]]);
            // Keep the start free and obstacles off the objects themselves; cuboids may be hit.
            if b.inflated(5.0).contains(&start, 0.0) || objs.iter().any(|(o, _, _)| o.inflated(2.0).intersects(&b)) {
                continue;
            }
            obs.push(b);
            break;
        }
    }
    let comment = format!("# Random world: seed {seed}, {} objects, {} obstacles (planner gen-world).", objs.len(), obs.len());
    let corners = |b: &Aabb| (round3(&b.min), round3(&b.max));
    let mut assessment_section = None;
    if assessment && !objs.is_empty() {
        let boxes: Vec<Aabb> = objs.iter().map(|(b, _, _)| *b).chain(obs.iter().copied()).collect();
        let mut waypoints = Vec::new();
        let mut tour = 0.0;
        let mut from = start;
        for (b, d, _) in &objs {
            let c = b.centre();
            // Beside each side of the object, half way out to its search distance, 15 m up.
            let candidates =
                [[b.min[0] - 0.5 * d, c[1]], [b.max[0] + 0.5 * d, c[1]], [c[0], b.min[1] - 0.5 * d], [c[0], b.max[1] + 0.5 * d]]
                    .map(|[x, y]| [x, y, 15.0]);
            let free = |p: &[f64; 3]| {
                (0..2).all(|k| p[k] > 5.0 && p[k] < area[k] - 5.0) && !boxes.iter().any(|o| o.inflated(3.0).contains(p, 0.0))
            };
            let crossings = |p: &[f64; 3]| obs.iter().filter(|o| o.segment_intersects(&start, p)).count();
            let best = candidates.iter().filter(|p| free(p)).max_by_key(|p| crossings(p));
            if let Some(p) = best {
                tour += world::model::geometry::dist(&from, p);
                from = *p;
                waypoints.push(*p);
            }
        }
        if !waypoints.is_empty() {
            // About 10 m/s along the straight tour, with room for detours round obstacles.
            let horizon = ((tour / 10.0).ceil() as usize + 15).clamp(20, 80);
            assessment_section = Some(AssessmentConfig {
                horizon,
                waypoints: Some(waypoints.iter().map(round3).collect()),
                time_limit_s: 20.0,
                mip_rel_gap: 0.01,
            });
        }
    }
    let file = ScenarioFile {
        name: format!("random-{seed}"),
        agent: AgentConfig {
            dt: 1.0,
            mass: 3.35,
            drag: 0.2,
            u_max: 20.0,
            v_max: 15.0,
            start: round3(&start),
            start_velocity: [0.0; 3],
            safety_margin: 1.0,
            horizontal_speed_max: None,
            climb_speed_max: None,
            sink_speed_max: None,
            tilt_max_deg: None,
            horizontal_accel_max: None,
        },
        camera: CameraConfig { fov_deg: 60.0 },
        search: SearchConfig {
            horizon: 10,
            weights: [0.3, 0.001, 1.5],
            max_steps: 300,
            cuboid_mode: CuboidMode::default(),
            cuboid_depth: 2.0,
            time_limit_s: 2.0,
        },
        assessment: assessment_section,
        bounds: Some(BoundsConfig { min: [0.0; 3], max: area }),
        objects: objs
            .iter()
            .map(|(b, d, faces)| {
                let (min, max) = corners(b);
                ObjectConfig { min, max, distance: round2(*d), faces: faces.clone() }
            })
            .collect(),
        obstacles: obs
            .iter()
            .map(|b| {
                let (min, max) = corners(b);
                ObstacleConfig { min, max }
            })
            .collect(),
    };
    // Plain data (finite numbers, strings, arrays, tables) always serializes.
    let text = toml::to_string(&file).expect("a generated scenario serializes to TOML");
    format!("{comment}\n{text}")
}

/// `x` to 2 decimals exactly as `{:.2}` writes it (so the files stay short and a world is the same
/// as when it was written with `format!`).
fn round2(x: f64) -> f64 {
    format!("{x:.2}").parse().expect("a formatted f64 parses")
}

fn round3(v: &Vec3) -> Vec3 {
    v.map(round2)
}

/// `planner gen-world --seed N --objects K --obstacles M [--out FILE]`.
/// `planner gen-world`.
#[derive(clap::Args, Debug, Clone, PartialEq)]
pub struct GenWorldArgs {
    /// Seed of the world (the same seed gives the same world).
    #[arg(long)]
    pub seed: u64,
    /// Objects of interest.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(0..=world::scenario::MAX_OBJECTS as u64))]
    pub objects: u64,
    /// Obstacles.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=world::scenario::MAX_OBSTACLES as u64))]
    pub obstacles: u64,
    /// Adds an assessment (P1) through waypoints near the objects, on a map that starts empty.
    #[arg(long)]
    pub assessment: bool,
    /// Writes the TOML here (default: standard output).
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Side of the square area [m] (default 500; `bench scale` uses 900).
    #[arg(long)]
    pub area: Option<f64>,
}

/// Why `planner gen-world` wrote nothing.
#[derive(Debug, thiserror::Error)]
pub enum GenWorldError {
    /// Exit status 2.
    #[error("--area: expected a side >= 200 m, got {0}")]
    Area(f64),
    #[error("{path}: cannot write: {source}")]
    Write {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// `planner gen-world`: the TOML to `--out`, or to standard output.
pub fn cli(a: &GenWorldArgs) -> Result<(), GenWorldError> {
    let area = match a.area {
        None => AREA,
        Some(side) if side.is_finite() && side >= 200.0 => [side, side, AREA[2]],
        Some(side) => return Err(GenWorldError::Area(side)),
    };
    let text = generate_world_in(a.seed, a.objects as usize, a.obstacles as usize, a.assessment, area);
    match &a.out {
        Some(path) => {
            crate::bench::write_file(path, &text).map_err(|source| GenWorldError::Write { path: path.clone(), source })?;
            eprintln!("[out] {}", path.display());
        }
        None => print!("{text}"),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use world::scenario::Scenario;

    macro_rules! fixture {
        ($file:literal, $seed:expr, $objects:expr, $obstacles:expr, $assessment:expr) => {
            ($file, include_str!(concat!("../tests/fixtures/gen-world/", $file)), $seed, $objects, $obstacles, $assessment)
        };
    }

    /// `planner gen-world` output as written with `format!` before the serde rewrite: (file, text,
    /// seed, objects, obstacles, assessment).
    const FIXTURES: [(&str, &str, u64, usize, usize, bool); 7] = [
        fixture!("seed1-o1-b0.toml", 1, 1, 0, false),
        fixture!("seed7-o3-b5.toml", 7, 3, 5, false),
        fixture!("seed3-o2-b2.toml", 3, 2, 2, false),
        fixture!("seed42-o4-b12-assessment.toml", 42, 4, 12, true),
        fixture!("seed2026-o6-b20-assessment.toml", 2026, 6, 20, true),
        fixture!("seed5-o2-b8-assessment.toml", 5, 2, 8, true),
        fixture!("seed11-o0-b3-assessment.toml", 11, 0, 3, true),
    ];

    /// Everything the planner takes from a scenario (agent, camera, search, assessment, bounds,
    /// objects, obstacles) plus the P1 waypoints it derives, as one comparable value.
    fn world(file: &str, text: &str) -> serde_json::Value {
        let scn = Scenario::parse(text, Path::new(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        let mut v = serde_json::to_value(&scn).unwrap();
        v["assessment_waypoints"] = serde_json::to_value(scn.assessment_waypoints()).unwrap();
        v
    }

    #[test]
    fn the_serde_file_is_the_same_world_as_the_format_file() {
        for (file, old, seed, objects, obstacles, assessment) in FIXTURES {
            let new = generate_world(seed, objects, obstacles, assessment);
            assert_eq!(world(file, &new), world(file, old), "{file}: a different world\n{new}");
            assert_eq!(new.lines().next(), old.lines().next(), "{file}: leading comment");
            assert_eq!(new.contains("[assessment]"), old.contains("[assessment]"), "{file}");
            assert_eq!(new.matches("[[object]]").count(), old.matches("[[object]]").count(), "{file}");
            assert_eq!(new.matches("[[obstacle]]").count(), old.matches("[[obstacle]]").count(), "{file}");
        }
        // The fixtures cover worlds with and without an assessment section, obstacles and objects.
        let olds: Vec<&str> = FIXTURES.iter().map(|f| f.1).collect();
        assert!(olds.iter().any(|t| t.contains("[assessment]")) && olds.iter().any(|t| !t.contains("[assessment]")));
        assert!(olds.iter().any(|t| !t.contains("[[obstacle]]")) && olds.iter().any(|t| !t.contains("[[object]]")));
    }

    #[test]
    fn numbers_keep_at_most_two_decimals() {
        let text = generate_world(42, 4, 12, true);
        for number in text.lines().skip(1).flat_map(|l| l.split(|c: char| !(c.is_ascii_digit() || c == '.'))) {
            if let Some((_, decimals)) = number.split_once('.') {
                assert!(decimals.len() <= 2 || number == "0.001", "{number:?} in\n{text}");
            }
        }
    }
}
