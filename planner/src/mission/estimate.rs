//! The planner's position estimate and the margins it needs against the estimate's error.
//!
//! A state sample carries the estimator's position error (`position_sigma_m`, 1-sigma per axis).
//! The mission low-passes the measured position with the position row of the agent's dynamics
//! (agent_dynamics: `p_t = p_{t-1} + dT v_{t-1}`), a scalar Kalman filter per axis, and plans,
//! credits and checks safety on the filtered position. From the filtered error it derives the
//! margins: a cuboid is credited only when the estimate is inside it shrunk by `k` sigma, the MPC
//! aims at the cuboids shrunk by that plus a landing allowance, and the keep-out boxes are grown by
//! `k` sigma on top of the safety margin. With sigma 0 (`planner simulate`) the estimate is the
//! measurement and every margin is 0: the mission decides exactly as without this module.
//! docs/formulation.md ("Margins against the state estimate's error") gives the reasons.

use world::model::dynamics::AgentState;
use world::model::geometry::Aabb;

/// An innovation beyond this many sigmas on any axis resets the filter to the measurement (the
/// vehicle did not move as the model says: a resumed estimator, a braking failsafe, a bad model).
pub(crate) const RESET_GATE_SIGMAS: f64 = 5.0;
/// The margins follow the wire's sigma rounded up to this step [m], so that a sigma that jitters
/// (a real estimator's covariance) does not rebuild the search model every tick.
pub(crate) const SIGMA_STEP_M: f64 = 0.05;
/// Smallest width a shrunk cuboid keeps on each axis [m] (the MPC still has a target).
pub(crate) const MIN_TARGET_WIDTH_M: f64 = 0.01;

/// How the filter predicts the next position from the last filtered one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Prediction {
    /// `p_t = p_{t-1} + dT v_{t-1}`, the position row of (agent_dynamics): what the stubs' plant
    /// (and `simulate`) flies, whose velocity jumps at the step.
    #[default]
    StepVelocity,
    /// `p_t = p_{t-1} + dT (v_{t-1} + v_t) / 2` with the two measured velocities: a vehicle whose own
    /// controller changes the velocity smoothly within the step (PX4's position controller).
    // On a PX4 run's recorded states its innovation is p50 0.07 m and p99 0.24 m, where the paper's
    // row gives p50 0.61 m and p99 2.0 m and resets at the gate 71 times in 264 steps.
    MeanVelocity,
}

/// How the estimate is filtered and how wide its margins are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimateSettings {
    /// `k`: margins are `k` filtered sigmas per axis (3: a Gaussian error per axis stays inside
    /// with 99.7 %, all three axes with 99.2 %).
    pub credit_sigmas: f64,
    /// `q`: 1-sigma error the position prediction `p_{t-1} + dT v_{t-1}` gains per step [m]: `dT`
    /// times the velocity's error plus model mismatch. The estimator stub's is 0 (its velocity is
    /// the plant's, its dynamics are the model's); 0.02 m keeps the filter from trusting the model
    /// forever (its steady state stays responsive within ~25 steps at sigma 0.5 m).
    pub process_sigma_m: f64,
    /// The position prediction the filter updates.
    pub prediction: Prediction,
}

impl Default for EstimateSettings {
    fn default() -> Self {
        Self { credit_sigmas: 3.0, process_sigma_m: 0.02, prediction: Prediction::StepVelocity }
    }
}

/// The margins of one wire sigma (see [`EstimateMargins::for_sigma`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EstimateMargins {
    /// The wire sigma (rounded up to [`SIGMA_STEP_M`]) these margins are for [m].
    pub sigma_m: f64,
    /// The filter's steady-state sigma at that wire sigma [m].
    pub filtered_sigma_m: f64,
    /// Added to the safety margin when the keep-out boxes are grown [m].
    pub keep_out_extra_m: f64,
    /// The cuboids the MPC aims at are shrunk by this on each side [m].
    pub target_shrink_m: f64,
}

impl EstimateMargins {
    /// `k sigma_ss` for the keep-out boxes; `k sigma_ss` plus two sigmas of one filter update (the
    /// estimate lands within that of where the plan put it) for the MPC's targets.
    pub(crate) fn for_sigma(sigma_m: f64, s: &EstimateSettings) -> Self {
        if sigma_m <= 0.0 {
            return Self::default();
        }
        let (prior, posterior) = steady_state_variance(sigma_m * sigma_m, s.process_sigma_m * s.process_sigma_m);
        let filtered = posterior.sqrt();
        // One update moves the estimate by K * innovation, innovation variance prior + R.
        let landing = 2.0 * prior / (prior + sigma_m * sigma_m).sqrt();
        Self {
            sigma_m,
            filtered_sigma_m: filtered,
            keep_out_extra_m: s.credit_sigmas * filtered,
            target_shrink_m: s.credit_sigmas * filtered + landing,
        }
    }
}

/// Steady state `(P-, P)` of the scalar filter with measurement variance `r` and per-step process
/// variance `q`: `P- = P + q`, `P = P- r / (P- + r)`, so `P-^2 - q P- - q r = 0`.
pub(crate) fn steady_state_variance(r: f64, q: f64) -> (f64, f64) {
    let prior = 0.5 * (q + (q * q + 4.0 * q * r).sqrt());
    if prior <= 0.0 {
        return (0.0, 0.0);
    }
    (prior, prior * r / (prior + r))
}

/// `b` shrunk by `m` on each side, keeping at least [`MIN_TARGET_WIDTH_M`] per axis (about its
/// centre); `m <= 0` returns `b` unchanged.
pub fn shrunk(b: &Aabb, m: f64) -> Aabb {
    if m <= 0.0 {
        return *b;
    }
    let mut out = *b;
    for k in 0..3 {
        let half = 0.5 * (b.max[k] - b.min[k]);
        let s = m.min(half - 0.5 * MIN_TARGET_WIDTH_M).max(0.0);
        out.min[k] += s;
        out.max[k] -= s;
    }
    out
}

/// The scalar Kalman filter per axis over the position row of (agent_dynamics) (or the mean
/// velocity's, [`Prediction::MeanVelocity`]).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PositionFilter {
    /// The last state's sequence, its filtered state (measured velocity) and the position variance.
    last: Option<(u64, AgentState, f64)>,
    /// Resets by the innovation gate.
    pub gate_resets: usize,
}

impl PositionFilter {
    /// The filtered state for the measured `state` with position error `sigma_m`, and its sigma.
    ///
    /// Predict `p- = p_{t-1} + dT v_{t-1}` (agent_dynamics, position row: the control does not
    /// enter it; with [`Prediction::MeanVelocity`] `dT (v_{t-1} + v_t) / 2`), `P- = P + q^2`;
    /// update with `K = P- / (P- + sigma^2)`. A state that does not follow the last one (a lost
    /// sample, a restart) or whose innovation is beyond [`RESET_GATE_SIGMAS`] starts the filter
    /// again at the measurement.
    pub fn update(&mut self, dt: f64, sequence: u64, state: &AgentState, sigma_m: f64, s: &EstimateSettings) -> (AgentState, f64) {
        let q_m = s.process_sigma_m;
        let r = sigma_m * sigma_m;
        if sigma_m <= 0.0 {
            self.last = Some((sequence, *state, 0.0));
            return (*state, 0.0);
        }
        let mut out = *state;
        let mut variance = r;
        if let Some((_, prev, p)) = self.last.filter(|(s, _, _)| sequence == s + 1) {
            let prior_var = p + q_m * q_m;
            let velocity: [f64; 3] = match s.prediction {
                Prediction::StepVelocity => prev.velocity,
                Prediction::MeanVelocity => std::array::from_fn(|k| 0.5 * (prev.velocity[k] + state.velocity[k])),
            };
            let prior: [f64; 3] = std::array::from_fn(|k| prev.position[k] + dt * velocity[k]); // (agent_dynamics)
            let gate = RESET_GATE_SIGMAS * (prior_var + r).sqrt();
            if (0..3).all(|k| (state.position[k] - prior[k]).abs() <= gate) {
                let gain = prior_var / (prior_var + r);
                for k in 0..3 {
                    out.position[k] = prior[k] + gain * (state.position[k] - prior[k]);
                }
                variance = (1.0 - gain) * prior_var;
            } else {
                self.gate_resets += 1;
            }
        }
        self.last = Some((sequence, out, variance));
        (out, variance.sqrt())
    }

    pub fn reset(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(process_sigma_m: f64, prediction: Prediction) -> EstimateSettings {
        EstimateSettings { process_sigma_m, prediction, ..Default::default() }
    }

    #[test]
    fn sigma_zero_is_the_measurement_and_no_margin() {
        let mut f = PositionFilter::default();
        let x = AgentState { position: [1.0, 2.0, 3.0], velocity: [4.0, 0.0, 0.0] };
        assert_eq!(f.update(1.0, 0, &x, 0.0, &settings(0.02, Prediction::StepVelocity)), (x, 0.0));
        assert_eq!(f.update(1.0, 1, &x, 0.0, &settings(0.02, Prediction::StepVelocity)), (x, 0.0));
        assert_eq!(EstimateMargins::for_sigma(0.0, &EstimateSettings::default()), EstimateMargins::default());
        let b = Aabb::new([0.0; 3], [1.18; 3]);
        assert_eq!(shrunk(&b, 0.0), b);
    }

    /// A vehicle at constant velocity measured with sigma 0.5 m: the filtered error settles near the
    /// closed-form steady state, far below the measurement's.
    #[test]
    fn the_filter_reduces_the_error_to_its_steady_state() {
        let (sigma, q, dt) = (0.5, 0.02, 1.0);
        let mut f = PositionFilter::default();
        let mut seed = 7u64;
        let mut gauss = || {
            // Sum of 12 uniforms - 6: a unit-variance approximation, enough for a test.
            (0..12)
                .map(|_| {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    (seed >> 11) as f64 / (1u64 << 53) as f64
                })
                .sum::<f64>()
                - 6.0
        };
        let (mut sq, mut n, mut last_sigma) = (0.0, 0, 0.0);
        for t in 0..400u64 {
            let truth = [3.0 * t as f64, -(t as f64), 10.0];
            let measured = AgentState { position: truth.map(|v| v + sigma * gauss()), velocity: [3.0, -1.0, 0.0] };
            let (est, s) = f.update(dt, t, &measured, sigma, &settings(q, Prediction::StepVelocity));
            if t >= 100 {
                sq += (0..3).map(|k| (est.position[k] - truth[k]).powi(2)).sum::<f64>() / 3.0;
                n += 1;
            }
            last_sigma = s;
        }
        let rms = (sq / n as f64).sqrt();
        let ss = steady_state_variance(sigma * sigma, q * q).1.sqrt();
        assert!((last_sigma - ss).abs() < 1e-6, "{last_sigma} vs {ss}");
        assert!(ss < 0.11 && rms < 2.0 * ss, "rms {rms}, steady state {ss}");
        assert_eq!(f.gate_resets, 0);
        // A jump the model cannot explain restarts the filter at the measurement.
        let jump = AgentState { position: [0.0; 3], velocity: [0.0; 3] };
        assert_eq!(f.update(dt, 400, &jump, sigma, &settings(q, Prediction::StepVelocity)), (jump, sigma));
        assert_eq!(f.gate_resets, 1);
    }

    /// A vehicle accelerating smoothly at 4 m/s^2 (as PX4's controller flies a new setpoint): the
    /// paper's row mispredicts by `a dT^2 / 2` = 2 m and resets at the gate every step; the mean
    /// velocity predicts it exactly and the filter settles.
    #[test]
    fn the_mean_velocity_follows_a_smoothly_accelerating_vehicle() {
        let (sigma, q, dt, a) = (0.25, 0.02, 1.0, 4.0);
        let truth = |t: u64| {
            let t = t as f64;
            AgentState { position: [0.5 * a * t * t, 0.0, 10.0], velocity: [a * t, 0.0, 0.0] }
        };
        let mut step = PositionFilter::default();
        let mut mean = PositionFilter::default();
        let mut last = (0.0, 0.0);
        for t in 0..10u64 {
            let s = step.update(dt, t, &truth(t), sigma, &settings(q, Prediction::StepVelocity)).1;
            let m = mean.update(dt, t, &truth(t), sigma, &settings(q, Prediction::MeanVelocity)).1;
            last = (s, m);
        }
        assert_eq!(step.gate_resets, 9);
        assert_eq!(mean.gate_resets, 0);
        assert_eq!(last.0, sigma, "a reset is back at the wire's sigma");
        assert!(last.1 < 0.5 * sigma, "filtered sigma {}", last.1);
    }

    #[test]
    fn margins_grow_with_sigma() {
        let s = EstimateSettings::default();
        let m = [0.1, 0.5, 1.0].map(|sigma| EstimateMargins::for_sigma(sigma, &s));
        for w in m.windows(2) {
            assert!(w[1].keep_out_extra_m > w[0].keep_out_extra_m && w[1].target_shrink_m > w[0].target_shrink_m, "{m:?}");
        }
        for x in &m {
            assert!(x.target_shrink_m > x.keep_out_extra_m && x.keep_out_extra_m > 0.0);
            assert!((x.keep_out_extra_m - 3.0 * x.filtered_sigma_m).abs() < 1e-12);
        }
        // A cuboid thinner than twice the shrink keeps a centred target of the minimum width.
        let b = Aabb::new([0.0; 3], [1.0, 4.0, 1.0]);
        let t = shrunk(&b, 0.7);
        assert!((t.max[0] - t.min[0] - MIN_TARGET_WIDTH_M).abs() < 1e-12 && (t.min[0] - 0.495).abs() < 1e-12);
        assert!((t.max[1] - t.min[1] - 2.6).abs() < 1e-12);
    }

    /// A sample 0.2 m inside a cuboid's face is credited with an exact state, not with a margin of
    /// 0.3 m; the centre is. A cuboid thinner than twice the margin is not credited at all.
    #[test]
    fn credit_with_margin_refuses_a_sample_near_the_edge() {
        use crate::mission::visits::Visits;
        use world::model::cuboids::SearchCuboid;
        use world::scenario::Face;
        let cuboid = |b: Aabb| SearchCuboid { object: 0, face: Face::ALL[0], cell: b, bounds: b, depth_range: [26.0, 28.0] };
        let b = Aabb::new([0.0; 3], [1.18; 3]);
        let near_edge = [0.2, 0.59, 0.59];
        let mut v = Visits::default();
        v.replace(vec![cuboid(b)], &[]);
        assert_eq!(v.observe(&near_edge, 0.3), 0, "0.2 m from the -x face, margin 0.3 m");
        assert_eq!(v.observe(&[0.59; 3], 0.3), 1, "the centre");
        let mut v = Visits::default();
        v.replace(vec![cuboid(b)], &[]);
        assert_eq!(v.observe(&near_edge, 0.0), 1, "an exact state credits as before");
        let mut v = Visits::default();
        v.replace(vec![cuboid(b)], &[]);
        assert_eq!(v.observe(&[0.59; 3], 0.6), 0, "thinner than 2 x 0.6 m: never from one sample");
    }

    /// The mission grows the keep-out boxes by `k sigma_f` of the state's sigma: a position 1.2 m
    /// from an obstacle is clear of the 1 m safety margin with an exact state, not at sigma 0.5 m.
    #[test]
    fn the_safety_margin_grows_with_the_states_sigma() {
        use crate::mission::{grown_keep_out_with, Job, MissionCore, PlannerOptions};
        use crate::safety::is_safe;
        use interfaces::{MapSample, WireBox};
        use world::map::scenario_on_map;
        let text = "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [50.0, 50.0, 10.0]\nsafety_margin = 1.0\n[camera]\nfov_deg = 60.0\n[search]\nhorizon = 5\nweights = [0.3, 0.001, 0.001]\nmax_steps = 10\n";
        let scn = world::scenario::Scenario::parse(text, std::path::Path::new("t.toml")).expect("scenario");
        let mut map = MapSample { version: 1, obstacle_count: 1, monotonic_ns: 1, ..Default::default() };
        map.obstacles[0] = WireBox { min: [100.0, 40.0, 0.0], max: [110.0, 60.0, 30.0] };
        let probe = AgentState { position: [98.8, 50.0, 10.0], velocity: [0.0; 3] };
        let mut extras = Vec::new();
        for sigma in [0.0, 0.5, 1.0] {
            let mut core = MissionCore::new(scn.clone(), PlannerOptions::default());
            core.on_map(&map);
            let _ = core.on_measured_state(0, AgentState { position: [50.0, 50.0, 10.0], velocity: [0.0; 3] }, sigma);
            let Some(Job::SetMap(_, m)) = core.next_job(None) else { panic!("the model is built first") };
            assert_eq!(m, *core.estimate_margins());
            assert_eq!(m, EstimateMargins::for_sigma(sigma, &EstimateSettings::default()));
            let keep_out = grown_keep_out_with(&scenario_on_map(&scn, &map), m.keep_out_extra_m);
            let safe = is_safe(&[50.0, 50.0, 10.0], &[probe], &keep_out, &scn.bounds, false);
            assert_eq!(safe, sigma == 0.0, "sigma {sigma}: extra {} m", m.keep_out_extra_m);
            extras.push(m.keep_out_extra_m);
        }
        assert!(extras[0] == 0.0 && extras[1] > 0.25 && extras[2] > extras[1], "{extras:?}");
    }
}
