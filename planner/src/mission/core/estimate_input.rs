//! The measured state into the mission core: the filtered estimate it plans on, and the margins
//! against the estimate's error (`mission::estimate`).

use super::*;

impl MissionCore {
    /// The filtered state of `measured`; follows the margins to the wire's sigma (rounded up to
    /// [`SIGMA_STEP_M`], lowered only after it fell by two steps), rebuilding the model and the
    /// keep-out boxes when they change.
    pub(super) fn estimate(&mut self, sequence: u64, measured: &AgentState, sigma_m: f64) -> AgentState {
        let (state, sigma) = self.filter.update(self.agent.dt, sequence, measured, sigma_m, &self.options.estimate);
        self.estimate_sigma_m = sigma;
        let stepped = (sigma_m / SIGMA_STEP_M).ceil() * SIGMA_STEP_M;
        let current = self.margins.sigma_m;
        if stepped > current + 1e-9 || stepped < current - 2.0 * SIGMA_STEP_M + 1e-9 {
            self.margins = EstimateMargins::for_sigma(stepped, &self.options.estimate);
            let allowance = self.options.replan_from.tracking_allowance_m();
            self.margins.keep_out_extra_m += allowance;
            self.margins.target_shrink_m += allowance;
            let m = &self.margins;
            eprintln!(
                "[mission] position sigma {:.2} m: filtered {:.3} m, credit {:.2} m, keep-out +{:.2} m, targets shrunk {:.2} m",
                m.sigma_m,
                m.filtered_sigma_m,
                self.options.estimate.credit_sigmas * m.filtered_sigma_m,
                m.keep_out_extra_m,
                m.target_shrink_m
            );
            if let Some(map) = &self.latest_map {
                let scn = world::map::scenario_on_map(&self.scenario, map);
                self.fallback.keep_out = super::super::grown_keep_out_with(&scn, m.keep_out_extra_m);
                self.map_dirty = true;
            }
        }
        state
    }

    /// The margins against the estimate's error in force.
    pub fn estimate_margins(&self) -> &EstimateMargins {
        &self.margins
    }

    /// The filtered position's sigma now [m] (visits are credited with `k` of it).
    pub fn estimate_sigma_m(&self) -> f64 {
        self.estimate_sigma_m
    }
}
