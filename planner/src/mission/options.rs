//! The planner's settings: one typed, validated set for `planner simulate` and the pipeline's
//! `planner node` (both build their MPC and P1 from it, so they plan alike).

use thiserror::Error;

use super::credit::Credit;
use super::estimate::EstimateSettings;
use crate::milp::{OptionValue, SolverProfile, SolverSettings};
use crate::search::{Formulation, MpcSettings, P2Options, VisitOrder};
use world::scenario::{CuboidMode, Scenario};

/// How the planner plans. `Default` is the product's configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannerOptions {
    /// (P1) and (P2) as written in the paper, or the compact, obstacle-aware models.
    pub formulation: Formulation,
    /// Cuboid sizing; `None` takes the scenario's `search.cuboid_mode`.
    pub cuboids: Option<CuboidMode>,
    /// Create binaries only where the reachable boxes allow (P2).
    pub prune: bool,
    /// Offer HiGHS the shifted previous plan as a start (P2).
    pub warm_start: bool,
    /// Also offer straight pursuits of the target as starts (P2).
    pub pursuit_start: bool,
    /// Bound positions to where a plan can beat the warm start, before building (P2).
    pub incumbent_prune: bool,
    /// Passes of the incumbent boxes (>= 1).
    pub incumbent_passes: usize,
    /// Keep segments between samples out of obstacles (default) or only the samples (paper).
    pub segment_avoidance: bool,
    /// Override of the scenario's `search.max_steps`.
    pub max_steps: Option<usize>,
    /// HiGHS settings of the P2 solves; `None`: the profile's, with the scenario's time limit.
    pub solver: Option<SolverSettings>,
    /// Extra HiGHS options for the P2 solves, applied after the profile's.
    pub highs_options: Vec<(String, OptionValue)>,
    /// Base HiGHS settings of the P2 solves.
    pub solver_profile: SolverProfile,
    /// Range within which the map holds every box (the mapping's sensing range) [m]; `None`: the
    /// map is complete from the start. With a range, no step is taken whose braking path leaves
    /// the space the map has already seen (see `safety::commits_within`).
    pub sensing_range: Option<f64>,
    /// Filtering of the measured position and the margins against its error (`mission::estimate`).
    pub estimate: EstimateSettings,
    /// What earns a cuboid `V(n) = 1`: its cell imaged by the camera, or a position inside it (paper).
    pub credit: Credit,
    /// Sweep guidance: `x*` runs three steps' travel (`3 v_max dT`) ahead along a visiting order
    /// of the cuboids, rows first, so the UAV sweeps through them instead of stopping in each
    /// (`search/sweep.rs`); off: the centroid of the nearest, as the paper.
    pub sweep: bool,
    /// With `sweep`: a head-on approach to a row's first cuboid aims [`LEAD_IN_STEPS`] of travel
    /// back along the row first, so the UAV reaches the cell already moving along the row
    /// instead of braking to rest in it (`search/sweep.rs`).
    pub lead_in: bool,
    /// The lead-in's length in steps of full-speed travel (default [`LEAD_IN_STEPS`]); a vehicle
    /// that tracks the plan behind it (PX4) needs a longer one to settle on the row's plane before
    /// the cell (docs/formulation.md, "Sweep guidance").
    pub lead_in_steps: f64,
    /// How the next distance target is chosen (P2): the nearest (default; with `sweep`, by the
    /// sweep's order cost) or the first of a tour through all searchable cuboids.
    pub visit_order: VisitOrder,
    /// Tick budget of a P2 tick [ms]: HiGHS stops with its incumbent once guidance, build and
    /// solve have taken it; `None`: only the scenario's `search.time_limit_s` (the paper's solve).
    pub tick_budget_ms: Option<f64>,
    /// After each P2 MILP, fix its binaries and solve the exact squared objective (a QP).
    pub qp_polish: bool,
    /// Fly the tighter of the scenario's and the vehicle's limits once a vehicle limits sample
    /// arrives (the planner node); off in the paper's mode, which flies the scenario's alone.
    pub vehicle_limits: bool,
    /// Where each P2 solve starts: the measured state (the paper's MPC) or the previous plan's own
    /// next state while the vehicle keeps near it (docs/formulation.md, "Re-planning from the
    /// reference").
    pub replan_from: ReplanFrom,
}

/// The state a P2 solve starts from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReplanFrom {
    /// The measured (filtered) state, every tick, as the paper.
    Measured,
    /// The state the previous tick's solved plan predicted for this tick, as long as the measured
    /// position lies within `tolerance_m` of it on every axis (else the measured state). For a
    /// vehicle whose own controller tracks the plan (PX4): the plan stays one continuous reference
    /// instead of restarting from a vehicle that lags it. The keep-out boxes grow by the
    /// tolerance, and the MPC's targets shrink by it (to their centres, for a guaranteed cuboid),
    /// so that a vehicle off the reference by up to the tolerance is still clear and still images.
    Reference { tolerance_m: f64 },
}

impl ReplanFrom {
    /// How far the vehicle may be from the state planned on [m]: the keep-out boxes grow by it and
    /// the MPC's targets shrink by it.
    pub fn tracking_allowance_m(&self) -> f64 {
        match self {
            ReplanFrom::Measured => 0.0,
            ReplanFrom::Reference { tolerance_m } => *tolerance_m,
        }
    }
}

/// Length of sweep guidance's lead-in, in steps of full-speed travel (`v_max dT`); tuned on fig5,
/// fig6, integrated-fig6 and the `bench scale` worlds (docs/formulation.md, "Sweep guidance").
pub(crate) const LEAD_IN_STEPS: f64 = 1.0;

/// Default of [`PlannerOptions::tick_budget_ms`] [ms]: the p99 goal of a P2 tick (50 ms) less a
/// margin for HiGHS' overshoot past its limit (it checks between nodes) and the rollout.
pub(crate) const DEFAULT_TICK_BUDGET_MS: f64 = 40.0;

impl Default for PlannerOptions {
    fn default() -> Self {
        Self {
            formulation: Formulation::Compact,
            cuboids: None,
            prune: true,
            warm_start: true,
            pursuit_start: true,
            incumbent_prune: true,
            incumbent_passes: 1,
            segment_avoidance: true,
            max_steps: None,
            solver: None,
            highs_options: Vec::new(),
            solver_profile: SolverProfile::RealTime,
            sensing_range: None,
            estimate: EstimateSettings::default(),
            credit: Credit::Footprint,
            sweep: true,
            lead_in: true,
            lead_in_steps: LEAD_IN_STEPS,
            visit_order: VisitOrder::Nearest,
            tick_budget_ms: Some(DEFAULT_TICK_BUDGET_MS),
            qp_polish: false,
            vehicle_limits: true,
            replan_from: ReplanFrom::Measured,
        }
    }
}

/// A setting that cannot be used, named with the value.
#[derive(Debug, Error, PartialEq)]
pub enum OptionsError {
    #[error("incumbent passes: expected an integer >= 1, got {0}")]
    IncumbentPasses(usize),
    #[error("sensing range: expected a finite range > 0 m, got {0}")]
    SensingRange(f64),
    #[error("estimate credit sigmas: expected a finite k >= 0, got {0}")]
    CreditSigmas(f64),
    #[error("estimate process sigma: expected a finite sigma >= 0 m, got {0}")]
    ProcessSigma(f64),
    #[error("tick budget: expected a finite budget > 0 ms, got {0}")]
    TickBudget(f64),
    #[error("max steps: expected >= 1, got 0")]
    MaxSteps,
    #[error("re-planning tolerance: expected a finite tolerance > 0 m, got {0}")]
    ReplanTolerance(f64),
    #[error("lead-in: expected a finite length > 0 steps, got {0}")]
    LeadInSteps(f64),
    #[error("HiGHS option {name}={value:?}: {why}")]
    HighsOption { name: String, value: String, why: String },
}

impl PlannerOptions {
    /// The paper as written, for comparison: (P1) without obstacles, (P2) with its own binaries, no
    /// pruning, no warm start, HiGHS defaults, cell-sized cuboids and avoidance at the samples only.
    pub fn paper() -> Self {
        Self {
            formulation: Formulation::Paper,
            cuboids: Some(CuboidMode::Paper),
            prune: false,
            warm_start: false,
            pursuit_start: false,
            incumbent_prune: false,
            segment_avoidance: false,
            solver_profile: SolverProfile::HighsDefaults,
            credit: Credit::Cuboid,
            sweep: false,
            lead_in: false,
            lead_in_steps: LEAD_IN_STEPS,
            visit_order: VisitOrder::Nearest,
            tick_budget_ms: None,
            // The paper's model knows only the per-axis box: the vehicle's limits are not added
            // (the scenario's `[agent]` limits are, when the file states them).
            vehicle_limits: false,
            ..Self::default()
        }
    }

    /// Checks every field once; HiGHS options are tried on a HiGHS instance, so that a mistyped
    /// name or value is refused here and not silently by every later solve.
    pub fn validate(&self) -> Result<(), OptionsError> {
        if self.incumbent_passes < 1 {
            return Err(OptionsError::IncumbentPasses(self.incumbent_passes));
        }
        if let Some(r) = self.sensing_range {
            if !(r.is_finite() && r > 0.0) {
                return Err(OptionsError::SensingRange(r));
            }
        }
        let e = &self.estimate;
        if !(e.credit_sigmas.is_finite() && e.credit_sigmas >= 0.0) {
            return Err(OptionsError::CreditSigmas(e.credit_sigmas));
        }
        if !(e.process_sigma_m.is_finite() && e.process_sigma_m >= 0.0) {
            return Err(OptionsError::ProcessSigma(e.process_sigma_m));
        }
        if let Some(b) = self.tick_budget_ms {
            if !(b.is_finite() && b > 0.0) {
                return Err(OptionsError::TickBudget(b));
            }
        }
        if self.max_steps == Some(0) {
            return Err(OptionsError::MaxSteps);
        }
        if !(self.lead_in_steps.is_finite() && self.lead_in_steps > 0.0) {
            return Err(OptionsError::LeadInSteps(self.lead_in_steps));
        }
        if let ReplanFrom::Reference { tolerance_m } = self.replan_from {
            if !(tolerance_m.is_finite() && tolerance_m > 0.0) {
                return Err(OptionsError::ReplanTolerance(tolerance_m));
            }
        }
        for (name, value) in &self.highs_options {
            crate::milp::check_option(name, value).map_err(|why| OptionsError::HighsOption {
                name: name.clone(),
                value: format!("{value:?}"),
                why,
            })?;
        }
        Ok(())
    }

    /// The cuboid sizing in force for `scn`.
    pub fn cuboid_mode(&self, scn: &Scenario) -> CuboidMode {
        self.cuboids.unwrap_or(scn.search.cuboid_mode)
    }

    pub fn max_steps(&self, scn: &Scenario) -> usize {
        self.max_steps.unwrap_or(scn.search.max_steps)
    }

    /// The search MPC's settings for `scn`.
    pub fn mpc_settings(&self, scn: &Scenario) -> MpcSettings {
        let mut solver = self.solver.clone().unwrap_or_else(|| self.solver_profile.settings());
        if self.solver.is_none() {
            solver.time_limit_s = scn.search.time_limit_s;
            if self.solver_profile == SolverProfile::RealTime {
                solver.mip_abs_gap = real_time_abs_gap(scn.search.weights);
            }
        }
        solver.extra.extend(self.highs_options.iter().cloned());
        let travel = scn.agent_model().axis_speed() * scn.agent.dt;
        MpcSettings {
            horizon: scn.search.horizon,
            weights: scn.search.weights,
            p2: P2Options {
                formulation: self.formulation,
                prune: self.prune,
                segment_avoidance: self.segment_avoidance,
                incumbent_prune: self.incumbent_prune,
                incumbent_passes: self.incumbent_passes,
                ..Default::default()
            },
            warm_start: self.warm_start,
            pursuit_start: self.pursuit_start,
            solver,
            guidance_cell: 5.0,
            stall_ticks: 60,
            // Steps of full-speed travel along an axis: `v_max dT`, or the horizontal limit's when
            // it is tighter (`AgentModel::axis_speed`; the same numbers without it).
            sweep_lead_m: if self.sweep { 3.0 * travel } else { 0.0 },
            sweep_lead_in_m: if self.sweep && self.lead_in { self.lead_in_steps * travel } else { 0.0 },
            visit_order: self.visit_order,
            tick_budget_s: self.tick_budget_ms.map(|ms| 1e-3 * ms),
            qp_polish: self.qp_polish,
        }
    }
}

/// Absolute MIP gap of a P2 tick: stop once the incumbent is within this of the bound.
///
/// With visit rewards that matter (`c >= 0.01`), half the reward `c` of one cuboid, at most 1.0:
/// no visit is given up for the gap's sake. With negligible rewards (the paper's fig6 weights,
/// `c = 0.001`) only the distance term steers, and the gap is `a * 1 m^2`: a plan within 1 m^2 of
/// the optimum's averaged squared distance to the target (docs/performance.md, rung 6).
pub(crate) fn real_time_abs_gap(weights: [f64; 3]) -> f64 {
    let [a, _, c] = weights;
    if c >= 0.01 {
        (0.5 * c).min(1.0)
    } else {
        (a * 1.0).clamp(1e-6, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_settings_are_refused_naming_the_field() {
        assert_eq!(PlannerOptions::default().validate(), Ok(()));
        let o = PlannerOptions { incumbent_passes: 0, ..Default::default() };
        assert_eq!(o.validate(), Err(OptionsError::IncumbentPasses(0)));
        let o = PlannerOptions { sensing_range: Some(-1.0), ..Default::default() };
        assert_eq!(o.validate(), Err(OptionsError::SensingRange(-1.0)));
        let o = PlannerOptions { estimate: EstimateSettings { credit_sigmas: f64::NAN, ..Default::default() }, ..Default::default() };
        assert!(matches!(o.validate(), Err(OptionsError::CreditSigmas(_))));
        let o = PlannerOptions { estimate: EstimateSettings { process_sigma_m: -0.1, ..Default::default() }, ..Default::default() };
        assert_eq!(o.validate(), Err(OptionsError::ProcessSigma(-0.1)));
        for bad in [0.0, -1.0, f64::INFINITY] {
            let o = PlannerOptions { lead_in_steps: bad, ..Default::default() };
            assert!(matches!(o.validate(), Err(OptionsError::LeadInSteps(_))), "{bad}");
        }
        let o = PlannerOptions { highs_options: vec![("mip_rel_gapp".into(), OptionValue::Float(0.1))], ..Default::default() };
        let e = o.validate().expect_err("a mistyped HiGHS option name");
        assert!(e.to_string().contains("mip_rel_gapp"), "{e}");
        let o = PlannerOptions { highs_options: vec![("presolve".into(), OptionValue::Int(3))], ..Default::default() };
        assert!(o.validate().is_err(), "presolve takes a string");
        let o = PlannerOptions { highs_options: vec![("mip_rel_gap".into(), OptionValue::Float(0.1))], ..Default::default() };
        assert_eq!(o.validate(), Ok(()));
    }
}
