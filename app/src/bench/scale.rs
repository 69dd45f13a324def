//! `bench scale`: the closed loop of `simulate` on `gen-world` worlds of growing size (1-8 objects
//! and as many obstacles in 900 x 900 m), one row per world: how tick time and steps grow with the
//! number of cuboids.

use std::path::Path;

use serde::Serialize;

use planner::mission::summary::Percentiles;
use planner::mission::PlannerOptions;
use planner::search::VisitOrder;
use planner::simulate::simulate;
use world::model::cuboids::scenario_cuboids;
use world::scenario::Scenario;

/// Side of the square area of the worlds [m].
pub(crate) const AREA_SIDE_M: f64 = 900.0;

/// Seeds of the worlds unless `--seeds` says otherwise.
pub(crate) const DEFAULT_SEEDS: [u64; 1] = [1];

/// What to run.
#[derive(Clone, Debug)]
pub struct ScaleConfig {
    /// One world per (seed, object count); the obstacle count equals the object count.
    pub seeds: Vec<u64>,
    pub objects: std::ops::RangeInclusive<usize>,
    /// Search step cap per world; `None`: `steps_per_cuboid_cap` times the cuboids (at least the
    /// scenario's `max_steps`).
    pub max_steps: Option<usize>,
    pub steps_per_cuboid_cap: usize,
    /// Planner configurations, each a name of [`options_for`].
    pub configs: Vec<String>,
}

impl Default for ScaleConfig {
    fn default() -> Self {
        Self { seeds: DEFAULT_SEEDS.to_vec(), objects: 1..=8, max_steps: None, steps_per_cuboid_cap: 10, configs: vec!["default".into()] }
    }
}

/// Configurations of `bench scale`: `default` is [`PlannerOptions::default`]; `old-default` the
/// default before footprint credit, sweep guidance and the tick budget ([`super::old_default`]); `tour` and `no-budget` change one setting of
/// the default; `qp-polish` adds the QP polish to it.
pub(crate) const CONFIGURATIONS: [&str; 5] = ["default", "old-default", "tour", "no-budget", "qp-polish"];

pub fn options_for(name: &str) -> Option<PlannerOptions> {
    let d = PlannerOptions::default();
    match name {
        "default" => Some(d),
        "old-default" => Some(super::old_default()),
        "tour" => Some(PlannerOptions { visit_order: VisitOrder::Tour, ..d }),
        "no-budget" => Some(PlannerOptions { tick_budget_ms: None, ..d }),
        "qp-polish" => Some(PlannerOptions { qp_polish: true, ..d }),
        _ => None,
    }
}

/// One world's world file, as `planner gen-world --seed S --objects K --obstacles K --area 900`.
pub fn world(seed: u64, objects: usize) -> String {
    crate::world_gen::generate_world_in(seed, objects, objects, false, [AREA_SIDE_M, AREA_SIDE_M, crate::world_gen::AREA[2]])
}

#[derive(Clone, Debug, Serialize)]
pub struct ScaleRow {
    pub config: String,
    pub seed: u64,
    /// Objects and obstacles asked for; `gen-world` may place fewer (the world's name says).
    pub objects_asked: usize,
    pub objects: usize,
    pub obstacles: usize,
    pub cuboids: usize,
    pub binaries_max: usize,
    pub binaries_mean: f64,
    /// Search tick wall time (guidance + model build + solve) [ms].
    pub tick_ms: Percentiles,
    /// Share of tick time spent on guidance and model build.
    pub build_share: f64,
    /// Ticks whose solve stopped at the HiGHS time limit.
    pub time_limited: usize,
    pub steps: usize,
    pub steps_per_cuboid: f64,
    pub coverage: f64,
    pub imageable_coverage: f64,
    pub cuboids_visited: usize,
    pub status: String,
    pub fallbacks: usize,
    pub max_steps: usize,
    pub min_clearance_m: f64,
    /// Mean over solved ticks of the exact (squared) objective of the flown plan, and of what the
    /// QP polish took off the MILP solution's exact objective (0 without the polish).
    pub exact_objective_mean: f64,
    pub polish_gain_mean: f64,
    /// QP polish time per tick, p99 [ms].
    pub polish_ms_p99: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ScaleBench {
    pub area_m: [f64; 3],
    pub pinned_cpu: Option<usize>,
    pub rows: Vec<ScaleRow>,
}

/// Runs every (config, seed, objects) world; with `worlds_out`, also writes each world's TOML
/// there (`seed{S}-o{K}.toml`) so that another build can fly the same worlds.
pub fn run(cfg: &ScaleConfig, worlds_out: Option<&Path>, progress: bool) -> std::io::Result<ScaleBench> {
    let pinned = runtime::realtime::pin_current_thread(&[0]).is_ok().then_some(0);
    let mut rows = Vec::new();
    for &seed in &cfg.seeds {
        for k in cfg.objects.clone() {
            let text = world(seed, k);
            let file = format!("seed{seed}-o{k}.toml");
            if let Some(dir) = worlds_out {
                super::write_file(&dir.join(&file), &text)?;
            }
            let scn = Scenario::parse(&text, Path::new(&file)).map_err(|e| std::io::Error::other(e.to_string()))?;
            for name in &cfg.configs {
                let mut opt = options_for(name).ok_or_else(|| std::io::Error::other(format!("unknown configuration {name}")))?;
                let cuboids = scenario_cuboids(&scn, opt.cuboid_mode(&scn)).len();
                let max_steps = cfg.max_steps.unwrap_or((cfg.steps_per_cuboid_cap * cuboids).max(scn.search.max_steps));
                opt.max_steps = Some(max_steps);
                let t0 = std::time::Instant::now();
                let r = simulate(&scn, &opt, false);
                let s = &r.summary;
                let ticks: Vec<f64> = r.tick_stats.iter().map(|t| t.guidance_ms + t.build_ms + t.solve_ms).collect();
                let build: f64 = r.tick_stats.iter().map(|t| t.guidance_ms + t.build_ms).sum();
                let total: f64 = ticks.iter().sum();
                let solved: Vec<_> = r.tick_stats.iter().filter(|t| t.exact_objective.is_finite()).collect();
                let mean = |f: &dyn Fn(&planner::simulate::TickStats) -> f64| {
                    if solved.is_empty() {
                        f64::NAN
                    } else {
                        solved.iter().map(|t| f(t)).sum::<f64>() / solved.len() as f64
                    }
                };
                let polish_ms: Vec<f64> = r.tick_stats.iter().map(|t| t.polish_ms).collect();
                let row = ScaleRow {
                    config: name.clone(),
                    seed,
                    objects_asked: k,
                    objects: scn.objects.len(),
                    obstacles: scn.obstacles.len(),
                    cuboids: s.cuboids_total,
                    binaries_max: s.binaries.max,
                    binaries_mean: s.binaries.mean,
                    tick_ms: s.tick_ms,
                    build_share: if total > 0.0 { build / total } else { 0.0 },
                    time_limited: r.ticks.iter().filter(|t| t.status == "time_limited").count(),
                    steps: s.search_steps,
                    steps_per_cuboid: if s.cuboids_total > 0 { s.search_steps as f64 / s.cuboids_total as f64 } else { 0.0 },
                    coverage: s.coverage,
                    imageable_coverage: s.imageable_coverage,
                    cuboids_visited: s.cuboids_visited,
                    status: s.status.as_str().to_string(),
                    fallbacks: s.fallbacks,
                    max_steps,
                    min_clearance_m: s.min_clearance_m,
                    exact_objective_mean: mean(&|t| t.exact_objective),
                    polish_gain_mean: mean(&|t| t.exact_objective_milp - t.exact_objective),
                    polish_ms_p99: Percentiles::of(&polish_ms).p99,
                };
                if progress {
                    eprintln!(
                        "[bench scale] seed {seed}, {k} objects, {name}: {} cuboids, {} in {} steps, tick p99 {:.1} max {:.1} ms ({:.1} s)",
                        row.cuboids,
                        row.status,
                        row.steps,
                        row.tick_ms.p99,
                        row.tick_ms.max,
                        t0.elapsed().as_secs_f64()
                    );
                }
                rows.push(row);
            }
        }
    }
    Ok(ScaleBench { area_m: [AREA_SIDE_M, AREA_SIDE_M, crate::world_gen::AREA[2]], pinned_cpu: pinned, rows })
}

pub fn markdown(b: &ScaleBench) -> String {
    let mut s = format!(
        "### bench scale: gen-world worlds, {:.0} x {:.0} x {:.0} m (planner thread {})\n\n",
        b.area_m[0],
        b.area_m[1],
        b.area_m[2],
        b.pinned_cpu.map_or("not pinned".to_string(), |c| format!("pinned to CPU {c}"))
    );
    s += "| config | seed | objects | obstacles | cuboids | binaries max/mean | tick p50 ms | p99 | max | build share | time-limited | steps | steps/cuboid | coverage | imageable | status | exact objective mean (polish gain) |\n";
    s += "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for r in &b.rows {
        s += &format!(
            "| {} | {} | {} | {} | {} | {}/{:.1} | {:.1} | {:.1} | {:.1} | {:.0} % | {} | {} | {:.2} | {:.4} | {:.4} | {} | {:.3} ({:.4}) |\n",
            r.config,
            r.seed,
            r.objects,
            r.obstacles,
            r.cuboids,
            r.binaries_max,
            r.binaries_mean,
            r.tick_ms.p50,
            r.tick_ms.p99,
            r.tick_ms.max,
            100.0 * r.build_share,
            r.time_limited,
            r.steps,
            r.steps_per_cuboid,
            r.coverage,
            r.imageable_coverage,
            r.status,
            r.exact_objective_mean,
            r.polish_gain_mean
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_one_object_world_is_searched_completely() {
        let cfg = ScaleConfig { objects: 1..=1, ..Default::default() };
        let b = run(&cfg, None, false).unwrap();
        assert_eq!(b.rows.len(), 1);
        let r = &b.rows[0];
        assert_eq!((r.objects, r.obstacles), (1, 1), "{r:?}");
        // seed 1, one object: 10 cuboids, searched in 65 steps (68 nearest-first without a tick
        // budget, docs/performance.md "bench scale"); a stalling or wandering search takes more.
        assert_eq!(r.cuboids, 10, "{r:?}");
        assert!(r.steps <= 80, "{r:?}");
        assert_eq!(r.status, "complete", "{r:?}");
        assert_eq!(r.cuboids_visited, r.cuboids, "{r:?}");
        assert!(r.imageable_coverage > 0.99, "{r:?}");
        assert!(r.binaries_max > 0 && r.binaries_mean <= r.binaries_max as f64, "{r:?}");
        assert!(r.steps_per_cuboid > 0.0, "{r:?}");
    }

    #[test]
    fn the_worlds_are_the_seeded_gen_world_worlds_in_900_m() {
        let w = world(1, 3);
        assert_eq!(w, world(1, 3), "same seed, same world");
        assert_ne!(w, world(2, 3));
        let scn = Scenario::parse(&w, Path::new("w.toml")).unwrap();
        assert_eq!(scn.bounds.max[0], AREA_SIDE_M);
        assert_eq!(scn.objects.len(), 3);
    }
}
