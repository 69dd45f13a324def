//! The settings of the (P2) model builder, with their defaults and their validation.

use serde::{Deserialize, Serialize};

/// Which encoding of (P2) to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Formulation {
    /// (P2) as written: `b_{tau,n,l}`, `b~_{tau,n}`, `b^_n`, `y_n`, `z_{tau,psi,l}`, one blind big-M.
    Paper,
    /// One binary per (step, cuboid) and per (step, obstacle, separating face), per-face big-M.
    #[default]
    Compact,
}

impl Formulation {
    pub fn parse(text: &str) -> Result<Self, String> {
        match text {
            "paper" => Ok(Formulation::Paper),
            "compact" => Ok(Formulation::Compact),
            other => Err(format!("--formulation: expected paper or compact, got {other:?}")),
        }
    }
}

/// Tunable parts of the P2 model.
#[derive(Clone, Debug, PartialEq)]
pub struct P2Options {
    pub formulation: Formulation,
    /// Only create binaries for (step, cuboid) and (step, obstacle) pairs the reachable boxes
    /// allow, with big-M from the same boxes.
    pub prune: bool,
    /// Keep the segment between consecutive samples out of obstacles (the paper checks samples).
    pub segment_avoidance: bool,
    /// Extra distance beyond the inflated obstacle face that makes `>=` stand in for `>` (P2_5) [m].
    pub strict_margin: f64,
    /// First tangent point of the distance epigraph [m]; spacing doubles outwards.
    pub distance_resolution: f64,
    /// First tangent point of the control-change epigraph [N].
    pub control_resolution: f64,
    /// Ratio between consecutive tangent points (see `epigraph::tangent_points`).
    pub tangent_growth: f64,
    /// With [`P2Problem::incumbent`] known (compact and pruned only): bound each position to the
    /// box where a plan can still beat the incumbent's objective, and prune and size the big-M of
    /// every binary within that box instead of the reachable one (`incumbent_boxes`).
    pub incumbent_prune: bool,
    /// Passes of `incumbent_boxes` (>= 1; more tighten the reward bound, see docs/performance.md).
    pub incumbent_passes: usize,
}

/// A P2 option that would build no model (or never finish building one), named with its value.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum P2OptionsError {
    #[error("distance resolution: expected a finite first tangent point > 0 m, got {0}")]
    DistanceResolution(f64),
    #[error("control resolution: expected a finite first tangent point > 0 N, got {0}")]
    ControlResolution(f64),
    #[error("tangent growth: expected a finite ratio > 1, got {0}")]
    TangentGrowth(f64),
    #[error("strict margin: expected a finite margin >= 0 m, got {0}")]
    StrictMargin(f64),
    #[error("incumbent passes: expected an integer >= 1, got {0}")]
    IncumbentPasses(usize),
}

impl P2Options {
    /// Checks the fields the model builder relies on: the tangent points of (epigraph) grow from
    /// a positive first point by a ratio above 1, or their loop never reaches the range's end.
    pub fn validate(&self) -> Result<(), P2OptionsError> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(self.distance_resolution) {
            return Err(P2OptionsError::DistanceResolution(self.distance_resolution));
        }
        if !positive(self.control_resolution) {
            return Err(P2OptionsError::ControlResolution(self.control_resolution));
        }
        if !(self.tangent_growth.is_finite() && self.tangent_growth > 1.0) {
            return Err(P2OptionsError::TangentGrowth(self.tangent_growth));
        }
        if !(self.strict_margin.is_finite() && self.strict_margin >= 0.0) {
            return Err(P2OptionsError::StrictMargin(self.strict_margin));
        }
        if self.incumbent_passes < 1 {
            return Err(P2OptionsError::IncumbentPasses(self.incumbent_passes));
        }
        Ok(())
    }
}

impl Default for P2Options {
    fn default() -> Self {
        Self {
            formulation: Formulation::Compact,
            prune: true,
            segment_avoidance: true,
            strict_margin: 1e-3,
            distance_resolution: 0.5,
            control_resolution: 20.0,
            tangent_growth: 2.0,
            incumbent_prune: true,
            incumbent_passes: 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::{P2Model, P2Problem};
    use world::model::dynamics::{AgentModel, AgentState};
    use world::model::geometry::Aabb;

    #[test]
    fn options_that_would_never_finish_a_model_are_refused_naming_the_field() {
        assert_eq!(P2Options::default().validate(), Ok(()));
        let bad = |f: fn(&mut P2Options)| {
            let mut o = P2Options::default();
            f(&mut o);
            o.validate()
        };
        // Growth 1 keeps the tangent point where it is; growth below 1 shrinks it towards 0.
        assert_eq!(bad(|o| o.tangent_growth = 1.0), Err(P2OptionsError::TangentGrowth(1.0)));
        assert_eq!(bad(|o| o.tangent_growth = 0.5), Err(P2OptionsError::TangentGrowth(0.5)));
        assert!(matches!(bad(|o| o.tangent_growth = f64::NAN), Err(P2OptionsError::TangentGrowth(_))));
        assert_eq!(bad(|o| o.distance_resolution = 0.0), Err(P2OptionsError::DistanceResolution(0.0)));
        assert_eq!(bad(|o| o.control_resolution = -20.0), Err(P2OptionsError::ControlResolution(-20.0)));
        assert_eq!(bad(|o| o.strict_margin = -1e-3), Err(P2OptionsError::StrictMargin(-1e-3)));
        assert_eq!(bad(|o| o.incumbent_passes = 0), Err(P2OptionsError::IncumbentPasses(0)));
        assert_eq!(P2OptionsError::TangentGrowth(1.0).to_string(), "tangent growth: expected a finite ratio > 1, got 1");
    }

    #[test]
    #[should_panic(expected = "P2Model::build: tangent growth: expected a finite ratio > 1, got 1")]
    fn a_model_with_refused_options_panics_instead_of_looping() {
        // The paper's agent: dT 1 s, 3.35 kg, drag 0.2, 15 m/s, 20 N.
        let model = AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0);
        let pb = P2Problem {
            model: &model,
            x0: AgentState::default(),
            horizon: 2,
            cuboids: &[],
            visited: &[],
            keep_out: &[],
            bounds: Aabb::new([-100.0, -100.0, 0.0], [100.0, 100.0, 100.0]),
            target: [10.0, 0.0, 10.0],
            weights: [1.0, 1.0, 1.0],
            incumbent: None,
        };
        P2Model::build(&pb, &P2Options { tangent_growth: 1.0, ..Default::default() });
    }
}
