//! `bench p1`: the paper's Fig. 7 study of (P1): runtime, explored nodes and final objective
//! against the number of waypoints, over seeded Monte Carlo trials.

use std::fmt::Write;

use serde::Serialize;

use super::SplitMix64;
use planner::assessment::plan_assessment;
use planner::milp::SolverSettings;
use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::Aabb;

#[derive(Clone, Debug)]
pub struct P1BenchConfig {
    pub waypoint_counts: Vec<usize>,
    pub trials: usize,
    pub horizon: usize,
    /// Area the waypoints are drawn from, uniformly [m].
    pub area: [f64; 3],
    pub seed: u64,
    /// HiGHS time limit per trial [s].
    pub time_limit_s: f64,
    pub mip_rel_gap: f64,
}

impl Default for P1BenchConfig {
    fn default() -> Self {
        // Sec. VII-B: 20 trials, 200 x 200 x 50 m, T = 50, 2..10 waypoints.
        Self {
            waypoint_counts: (2..=10).collect(),
            trials: 20,
            horizon: 50,
            area: [200.0, 200.0, 50.0],
            seed: 7,
            time_limit_s: 60.0,
            mip_rel_gap: 0.01,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct P1Row {
    pub waypoints: usize,
    pub trials: usize,
    pub runtime_s_mean: f64,
    pub runtime_s_max: f64,
    pub nodes_mean: f64,
    pub nodes_max: i64,
    pub objective_mean: f64,
    pub objective_max: f64,
    /// Trials that ended at the time limit (objective then is the incumbent's).
    pub time_limited: usize,
    pub binaries: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct P1Bench {
    pub horizon: usize,
    pub area: [f64; 3],
    pub seed: u64,
    pub time_limit_s: f64,
    pub mip_rel_gap: f64,
    pub rows: Vec<P1Row>,
}

/// The paper's agent (Sec. VII-A).
fn paper_agent() -> AgentModel {
    AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0)
}

pub fn run(cfg: &P1BenchConfig, progress: bool) -> P1Bench {
    let agent = paper_agent();
    let bounds = Aabb::new([0.0; 3], cfg.area);
    let solver = SolverSettings { time_limit_s: cfg.time_limit_s, mip_rel_gap: cfg.mip_rel_gap, mip_abs_gap: 0.5, ..Default::default() };
    let mut rows = Vec::new();
    for &k in &cfg.waypoint_counts {
        let mut rng = SplitMix64(cfg.seed ^ (k as u64).wrapping_mul(0x9E37_79B9));
        let (mut times, mut nodes, mut objs, mut limited, mut bins) = (Vec::new(), Vec::new(), Vec::new(), 0, 0);
        for trial in 0..cfg.trials {
            let waypoints: Vec<[f64; 3]> =
                (0..k).map(|_| [rng.uniform(0.0, cfg.area[0]), rng.uniform(0.0, cfg.area[1]), rng.uniform(0.0, cfg.area[2])]).collect();
            // Start at the area's corner on the ground, at rest.
            let x0 = AgentState { position: [0.0, 0.0, 0.0], velocity: [0.0; 3] };
            let plan = plan_assessment(&agent, &x0, &waypoints, cfg.horizon, &bounds, &solver);
            times.push((plan.build_ms + plan.solve_ms) / 1e3);
            nodes.push(plan.nodes);
            objs.push(plan.objective);
            limited += (plan.status != planner::milp::SolveStatus::Optimal) as usize;
            bins = plan.binaries;
            if progress {
                eprintln!(
                    "[bench p1] {k} waypoints, trial {}/{}: {} {:.2} s, nodes {}, objective {:.3}",
                    trial + 1,
                    cfg.trials,
                    plan.status.as_str(),
                    times.last().unwrap(),
                    plan.nodes,
                    plan.objective
                );
            }
        }
        let n = cfg.trials.max(1) as f64;
        rows.push(P1Row {
            waypoints: k,
            trials: cfg.trials,
            runtime_s_mean: times.iter().sum::<f64>() / n,
            runtime_s_max: times.iter().copied().fold(0.0, f64::max),
            nodes_mean: nodes.iter().sum::<i64>() as f64 / n,
            nodes_max: nodes.iter().copied().max().unwrap_or(0),
            objective_mean: objs.iter().filter(|o| o.is_finite()).sum::<f64>() / n,
            objective_max: objs.iter().copied().filter(|o| o.is_finite()).fold(0.0, f64::max),
            time_limited: limited,
            binaries: bins,
        });
    }
    P1Bench { horizon: cfg.horizon, area: cfg.area, seed: cfg.seed, time_limit_s: cfg.time_limit_s, mip_rel_gap: cfg.mip_rel_gap, rows }
}

pub fn markdown(b: &P1Bench) -> String {
    let mut s = format!(
        "### bench p1: T = {}, area {} x {} x {} m, seed {}, gap {} %, time limit {} s\n\n",
        b.horizon,
        b.area[0],
        b.area[1],
        b.area[2],
        b.seed,
        100.0 * b.mip_rel_gap,
        b.time_limit_s
    );
    s += "| waypoints | trials | binaries | runtime mean s | runtime max s | nodes mean | nodes max | objective mean | objective max | time-limited |\n";
    s += "|---|---|---|---|---|---|---|---|---|---|\n";
    for r in &b.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.3} | {:.3} | {:.1} | {} | {:.2} | {:.2} | {} |",
            r.waypoints,
            r.trials,
            r.binaries,
            r.runtime_s_mean,
            r.runtime_s_max,
            r.nodes_mean,
            r.nodes_max,
            r.objective_mean,
            r.objective_max,
            r.time_limited
        );
    }
    s
}

/// Fig. 7a/7b as one SVG: mean runtime and mean nodes (left), mean objective (right).
pub fn svg(b: &P1Bench) -> String {
    let (w, h) = (900.0, 380.0);
    let mut s =
        format!(r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif">"#);
    s += r#"<rect width="100%" height="100%" fill="white"/>"#;
    let xs: Vec<f64> = b.rows.iter().map(|r| r.waypoints as f64).collect();
    // Per panel: its title and its series (name, colour, values).
    type Series<'a> = (&'a str, &'a str, Vec<f64>);
    let panels: [(&str, Vec<Series>); 2] = [
        (
            "(a) runtime and explored nodes",
            vec![
                ("mean runtime [s]", "#1f77b4", b.rows.iter().map(|r| r.runtime_s_mean).collect()),
                ("mean nodes (/1000)", "#d62728", b.rows.iter().map(|r| r.nodes_mean / 1000.0).collect()),
            ],
        ),
        ("(b) final objective", vec![("mean objective [m]", "#2ca02c", b.rows.iter().map(|r| r.objective_mean).collect())]),
    ];
    for (pi, (title, series)) in panels.iter().enumerate() {
        let (x0, y0, pw, ph) = (60.0 + pi as f64 * 450.0, 40.0, 360.0, 280.0);
        let xmin = xs.first().copied().unwrap_or(0.0);
        let xmax = xs.last().copied().unwrap_or(1.0).max(xmin + 1.0);
        let ymax = series.iter().flat_map(|(_, _, v)| v.iter().copied()).filter(|v| v.is_finite()).fold(0.0, f64::max).max(1e-9) * 1.1;
        let px = |x: f64| x0 + (x - xmin) / (xmax - xmin) * pw;
        let py = |y: f64| y0 + ph - y / ymax * ph;
        let _ = write!(s, r#"<text x="{}" y="25" font-size="14" text-anchor="middle">{title}</text>"#, x0 + pw / 2.0);
        let _ = write!(s, r#"<rect x="{x0}" y="{y0}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#);
        for x in &xs {
            let _ = write!(s, r#"<text x="{}" y="{}" font-size="11" text-anchor="middle">{x}</text>"#, px(*x), y0 + ph + 15.0);
        }
        for i in 0..=4 {
            let y = ymax * i as f64 / 4.0;
            let _ = write!(s, r#"<text x="{}" y="{}" font-size="11" text-anchor="end">{:.2}</text>"#, x0 - 4.0, py(y) + 4.0, y);
            let _ = write!(s, r##"<line x1="{x0}" x2="{}" y1="{}" y2="{}" stroke="#ddd"/>"##, x0 + pw, py(y), py(y));
        }
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">number of waypoints</text>"#,
            x0 + pw / 2.0,
            y0 + ph + 32.0
        );
        for (si, (label, colour, ys)) in series.iter().enumerate() {
            let pts: Vec<String> =
                xs.iter().zip(ys).filter(|(_, y)| y.is_finite()).map(|(x, y)| format!("{:.1},{:.1}", px(*x), py(*y))).collect();
            let _ = write!(s, r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"/>"#, pts.join(" "));
            for p in &pts {
                let (a, c) = p.split_once(',').unwrap_or(("0", "0"));
                let _ = write!(s, r#"<circle cx="{a}" cy="{c}" r="3" fill="{colour}"/>"#);
            }
            let _ =
                write!(s, r#"<text x="{}" y="{}" font-size="12" fill="{colour}">{label}</text>"#, x0 + 10.0, y0 + 18.0 + 16.0 * si as f64);
        }
    }
    s += "</svg>\n";
    s
}

/// The paper-fig4 problem (7 waypoints, T = 55) solved to a proven 1 % relative gap.
pub fn fig4(scn: &world::scenario::Scenario, time_limit_s: f64) -> (serde_json::Value, String) {
    let agent = scn.agent_model();
    let x0 = AgentState { position: scn.agent.start, velocity: scn.agent.start_velocity };
    let horizon = scn.assessment.as_ref().map_or(55, |a| a.horizon);
    let waypoints = scn.assessment_waypoints();
    // A relative gap alone cannot be proven when the optimum is 0 m (every waypoint hit):
    // the absolute gap 0.5 m stops the search there as well.
    let solver = SolverSettings { time_limit_s, mip_rel_gap: 0.01, mip_abs_gap: 0.5, ..Default::default() };
    let plan = plan_assessment(&agent, &x0, &waypoints, horizon, &scn.bounds, &solver);
    let text = format!(
        "### bench p1: {} ({} waypoints, T = {}): {} in {:.2} s, objective {:.3} m, gap {:.4}, nodes {}, binaries {}\n",
        scn.name,
        waypoints.len(),
        horizon,
        plan.status.as_str(),
        (plan.build_ms + plan.solve_ms) / 1e3,
        plan.objective,
        plan.mip_gap,
        plan.nodes,
        plan.binaries
    );
    let value = serde_json::json!({
        "scenario": scn.name, "waypoints": waypoints.len(), "horizon": horizon,
        "status": plan.status.as_str(), "seconds": (plan.build_ms + plan.solve_ms) / 1e3,
        "objective": plan.objective, "mip_gap": plan.mip_gap, "nodes": plan.nodes,
        "binaries": plan.binaries, "visit_l1_m": plan.visit_l1,
    });
    (value, text)
}
