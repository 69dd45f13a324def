//! `bench p2`: the closed loop of `simulate` once per configuration, side by side.

use serde::Serialize;

use super::Quantiles;
use planner::milp::SolverProfile;
use planner::mission::PlannerOptions;
use planner::search::Formulation;
use planner::simulate::simulate;
use world::scenario::Scenario;

/// The four configurations, from the paper as written to the default.
pub(crate) const CONFIGURATIONS: [&str; 4] = ["paper", "compact", "compact+prune", "compact+prune+warm"];

/// Extra configurations that separate the effect of the HiGHS settings from the formulation.
/// `paper-as-written` is [`PlannerOptions::paper`]: also the paper's cell-sized cuboids and
/// avoidance at the samples only.
/// `old-default` is the default before footprint credit, sweep guidance and the tick budget ([`super::old_default`]).
pub(crate) const EXTRA_CONFIGURATIONS: [&str; 4] =
    ["paper+tuned-highs", "compact+prune+warm+highs-defaults", "paper-as-written", "old-default"];

/// `paper` is the paper's model solved off the shelf (HiGHS defaults, one thread); the others use
/// the real-time HiGHS settings unless their name says otherwise. The paper's model gets no tick
/// budget: it is the reference the others are timed against, and cut to the default's budget its
/// ticks would measure the budget (and its first solves end without a plan).
pub(crate) fn options_for(name: &str) -> PlannerOptions {
    if name == "paper-as-written" {
        return PlannerOptions::paper();
    }
    if name == "old-default" {
        return super::old_default();
    }
    let (formulation, prune, warm_start, profile) = match name {
        "paper" => (Formulation::Paper, false, false, SolverProfile::HighsDefaults),
        "paper+tuned-highs" => (Formulation::Paper, false, false, SolverProfile::RealTime),
        "compact" => (Formulation::Compact, false, false, SolverProfile::RealTime),
        "compact+prune" => (Formulation::Compact, true, false, SolverProfile::RealTime),
        "compact+prune+warm+highs-defaults" => (Formulation::Compact, true, true, SolverProfile::HighsDefaults),
        _ => (Formulation::Compact, true, true, SolverProfile::RealTime),
    };
    let tick_budget_ms = match formulation {
        Formulation::Paper => None,
        Formulation::Compact => PlannerOptions::default().tick_budget_ms,
    };
    PlannerOptions { formulation, prune, warm_start, solver_profile: profile, tick_budget_ms, ..Default::default() }
}

#[derive(Clone, Debug, Serialize)]
pub struct NodeStats {
    pub p50: f64,
    pub max: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct BinaryStats {
    pub max: usize,
    pub mean: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ConfigurationResult {
    pub name: String,
    pub highs_settings: SolverProfile,
    /// Search tick wall time (guidance + model build + solve) [ms].
    pub tick_ms: Quantiles,
    /// Share of tick time spent building the model (guidance included).
    pub build_share: f64,
    pub nodes: NodeStats,
    pub binaries: BinaryStats,
    pub warm_start_accepted: usize,
    pub steps: usize,
    pub coverage: f64,
    /// Flown steps until every imageable face point was imaged (`None`: never).
    pub steps_to_full_coverage: Option<usize>,
    pub min_clearance_m: f64,
    pub status: String,
    pub fallbacks: usize,
    /// This configuration's p99 over the `paper` configuration's p99 (same run).
    pub p99_ratio_to_paper: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct P2Bench {
    pub scenario: String,
    pub pinned_cpu: Option<usize>,
    pub configurations: Vec<ConfigurationResult>,
}

/// What `run` changes in every configuration.
#[derive(Clone, Debug, Default)]
pub struct RunSettings {
    /// Cap on the search steps (else the scenario's `search.max_steps`).
    pub max_steps: Option<usize>,
    /// Tick budget [ms] of the configurations that have one; 0: none; `None`: the planner's.
    pub tick_budget_ms: Option<f64>,
}

/// Runs every configuration in `names` on `scn`.
pub fn run(scn: &Scenario, names: &[&str], settings: &RunSettings, progress: bool) -> P2Bench {
    // Not migrated between cores mid-run; unpinned (and said so) when the OS refuses.
    let pinned = runtime::realtime::pin_current_thread(&[0]).is_ok().then_some(0);
    let mut configurations = Vec::new();
    for name in names {
        if progress {
            eprintln!("[bench p2] {}: {name} ...", scn.name);
        }
        let mut opt = options_for(name);
        opt.max_steps = settings.max_steps;
        if let (Some(ms), Some(_)) = (settings.tick_budget_ms, opt.tick_budget_ms) {
            opt.tick_budget_ms = (ms > 0.0).then_some(ms);
        }
        let t0 = std::time::Instant::now();
        let r = simulate(scn, &opt, false);
        let ticks: Vec<f64> = r.tick_stats.iter().map(|t| t.guidance_ms + t.build_ms + t.solve_ms).collect();
        let build: f64 = r.tick_stats.iter().map(|t| t.guidance_ms + t.build_ms).sum();
        let total: f64 = ticks.iter().sum();
        let nodes: Vec<f64> = r.tick_stats.iter().map(|t| t.nodes as f64).collect();
        let nq = Quantiles::of(&nodes);
        let s = &r.summary;
        if progress {
            eprintln!(
                "[bench p2] {}: {name}: {} in {} steps, tick p99 {:.1} ms ({:.1} s)",
                scn.name,
                s.status.as_str(),
                s.search_steps,
                Quantiles::of(&ticks).p99,
                t0.elapsed().as_secs_f64()
            );
        }
        configurations.push(ConfigurationResult {
            name: name.to_string(),
            highs_settings: opt.solver_profile,
            tick_ms: Quantiles::of(&ticks),
            build_share: if total > 0.0 { build / total } else { 0.0 },
            nodes: NodeStats { p50: nq.p50, max: nq.max },
            binaries: BinaryStats { max: s.binaries.max, mean: s.binaries.mean },
            warm_start_accepted: s.warm_start_accepted,
            steps: s.search_steps,
            coverage: s.coverage,
            steps_to_full_coverage: s.steps_to_full_coverage,
            min_clearance_m: s.min_clearance_m,
            status: s.status.as_str().to_string(),
            fallbacks: s.fallbacks,
            p99_ratio_to_paper: f64::NAN,
        });
    }
    if let Some(paper) = configurations.iter().find(|c| c.name == "paper").map(|c| c.tick_ms.p99) {
        for c in &mut configurations {
            c.p99_ratio_to_paper = if paper > 0.0 { c.tick_ms.p99 / paper } else { f64::NAN };
        }
    }
    P2Bench { scenario: scn.name.clone(), pinned_cpu: pinned, configurations }
}

pub fn markdown(b: &P2Bench) -> String {
    let mut s = format!(
        "### bench p2: {} (planner thread {})\n\n",
        b.scenario,
        b.pinned_cpu.map_or("not pinned".to_string(), |c| format!("pinned to CPU {c}"))
    );
    s += "| configuration | HiGHS settings | tick p50 ms | p95 | p99 | max | build share | nodes p50/max | binaries max/mean | warm starts | steps | coverage | steps to full coverage | min clearance m | p99 / paper |\n";
    s += "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for c in &b.configurations {
        s += &format!(
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} % | {:.0}/{:.0} | {}/{:.1} | {} | {}{} | {:.4} | {} | {:.2} | {:.3} |\n",
            c.name,
            match c.highs_settings {
                SolverProfile::HighsDefaults => "defaults",
                SolverProfile::RealTime => "real-time",
            },
            c.tick_ms.p50,
            c.tick_ms.p95,
            c.tick_ms.p99,
            c.tick_ms.max,
            100.0 * c.build_share,
            c.nodes.p50,
            c.nodes.max,
            c.binaries.max,
            c.binaries.mean,
            c.warm_start_accepted,
            c.steps,
            if c.status == "complete" { "" } else { " (incomplete)" },
            c.coverage,
            c.steps_to_full_coverage.map_or("never".to_string(), |n| n.to_string()),
            c.min_clearance_m,
            c.p99_ratio_to_paper
        );
    }
    s
}
