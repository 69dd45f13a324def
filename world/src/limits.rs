//! The motion limits in force and where each came from: the scenario's `[agent]`, the vehicle's
//! own ([`interfaces::VehicleLimitsSample`], scaled by the vehicle-limit fraction), or, when neither
//! states one, the paper's per-axis box (P2_9)-(P2_10) alone. The planner flies, per limit, the
//! tighter of the scenario's and the vehicle's; the summaries report this struct.

use serde::{Deserialize, Serialize};

use crate::model::dynamics::{norm_cut_loss, MotionLimits, NORM_CUTS};
use crate::scenario::{tilt_accel, AgentConfig};
use interfaces::{limit_bits, LimitsSource, VehicleLimitsSample};

/// Where a limit in force came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LimitSource {
    /// The scenario's `[agent]` key.
    Scenario,
    /// Read from the autopilot's parameters (scaled by the vehicle-limit fraction).
    Vehicle,
    /// The operator's assumed vehicle limits (`LimitsSource::Assumed`, scaled likewise).
    Assumed,
    /// Nobody states it: only the paper's per-axis `v_max` (P2_9) / `u_max` (P2_10) applies, so the
    /// diagonal allows `sqrt(2)` times `value`.
    PaperPerAxis,
}

/// One limit in force: its value and where it came from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LimitInForce {
    pub value: f64,
    pub source: LimitSource,
}

/// Every motion limit the planner's model (P1, P2, the fallback, the safety check) flies with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LimitsInForce {
    /// The paper's per-axis speed limit (P2_9) [m/s], always in force.
    pub v_max_per_axis_mps: f64,
    /// The paper's per-axis force limit (P2_10) [N], always in force.
    pub u_max_per_axis_n: f64,
    /// `|v_xy|` [m/s] (a norm by cuts; `paper_per_axis`: `v_max` per axis).
    pub horizontal_speed_mps: LimitInForce,
    /// `v_z <= climb` [m/s] (`paper_per_axis`: `v_max`).
    pub climb_speed_mps: LimitInForce,
    /// `v_z >= -sink` [m/s] (`paper_per_axis`: `v_max`).
    pub sink_speed_mps: LimitInForce,
    /// `|u_xy| / m` [m/s^2], from the tilt (`g tan(tilt)`) or a stated acceleration, the tighter
    /// (a norm by cuts; `paper_per_axis`: `u_max / m` per axis).
    pub horizontal_accel_mps2: LimitInForce,
    /// Sides of the inscribed polygon of each horizontal norm, and its worst-case loss (share).
    pub norm_cuts: usize,
    pub norm_cut_loss: f64,
    /// The share of the vehicle's limits planned with, when a vehicle sample is in force.
    pub vehicle_limit_fraction: Option<f64>,
}

impl LimitsInForce {
    /// The limits a scenario's `[agent]` states, the paper's per-axis box for the rest.
    pub fn of_scenario(a: &AgentConfig) -> Self {
        let l = a.motion_limits();
        let or_paper = |v: Option<f64>, paper: f64| match v {
            Some(value) => LimitInForce { value, source: LimitSource::Scenario },
            None => LimitInForce { value: paper, source: LimitSource::PaperPerAxis },
        };
        Self {
            v_max_per_axis_mps: a.v_max,
            u_max_per_axis_n: a.u_max,
            horizontal_speed_mps: or_paper(l.horizontal_speed, a.v_max),
            climb_speed_mps: or_paper(l.climb_speed, a.v_max),
            sink_speed_mps: or_paper(l.sink_speed, a.v_max),
            horizontal_accel_mps2: or_paper(l.horizontal_accel, a.u_max / a.mass),
            norm_cuts: NORM_CUTS,
            norm_cut_loss: norm_cut_loss(),
            vehicle_limit_fraction: None,
        }
    }

    /// These limits tightened, per limit, by a validated vehicle sample's known ones scaled by
    /// `fraction` (the vehicle's position loop needs the rest, docs/formulation.md). A tilt counts
    /// as its acceleration `g tan(tilt)`, scaled alike (the acceleration, not the angle).
    pub fn tightened_by(&self, s: &VehicleLimitsSample, fraction: f64) -> Self {
        let source = match LimitsSource::from_wire(s.source) {
            Some(LimitsSource::Assumed) => LimitSource::Assumed,
            _ => LimitSource::Vehicle,
        };
        let known = |bit: u32, v: f64| (s.known_mask & bit != 0).then_some(v * fraction);
        let tighter = |now: LimitInForce, vehicle: Option<f64>| match vehicle {
            // A stated limit loses only to a tighter one; the paper's box is replaced by any.
            Some(v) if v < now.value || now.source == LimitSource::PaperPerAxis => LimitInForce { value: v, source },
            _ => now,
        };
        let tilt = known(limit_bits::TILT, tilt_accel(s.tilt_max_deg));
        let accel = known(limit_bits::HORIZONTAL_ACCEL, s.horizontal_accel_max_mps2);
        let vehicle_accel = match (tilt, accel) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        let mut out = self.clone();
        out.horizontal_speed_mps = tighter(self.horizontal_speed_mps, known(limit_bits::HORIZONTAL_SPEED, s.horizontal_speed_max_mps));
        out.climb_speed_mps = tighter(self.climb_speed_mps, known(limit_bits::CLIMB_SPEED, s.climb_speed_max_mps));
        out.sink_speed_mps = tighter(self.sink_speed_mps, known(limit_bits::SINK_SPEED, s.sink_speed_max_mps));
        out.horizontal_accel_mps2 = tighter(self.horizontal_accel_mps2, vehicle_accel);
        out.vehicle_limit_fraction = Some(fraction);
        out
    }

    /// The model's limits (`PaperPerAxis` ones add nothing to the per-axis box).
    pub fn motion_limits(&self) -> MotionLimits {
        let stated = |l: &LimitInForce| (l.source != LimitSource::PaperPerAxis).then_some(l.value);
        MotionLimits {
            horizontal_speed: stated(&self.horizontal_speed_mps),
            climb_speed: stated(&self.climb_speed_mps),
            sink_speed: stated(&self.sink_speed_mps),
            horizontal_accel: stated(&self.horizontal_accel_mps2),
        }
    }

    /// Writes these limits into an `[agent]` section, so that everything built from the scenario
    /// (`Scenario::agent_model`, the sweep's lead lengths) flies them.
    pub fn apply_to(&self, a: &mut AgentConfig) {
        let l = self.motion_limits();
        a.horizontal_speed_max = l.horizontal_speed;
        a.climb_speed_max = l.climb_speed;
        a.sink_speed_max = l.sink_speed;
        // The acceleration already holds the tighter of the tilt's and the stated one.
        a.tilt_max_deg = None;
        a.horizontal_accel_max = l.horizontal_accel;
    }

    /// One line for logs: `horizontal 7.65 m/s (vehicle), climb ...`.
    pub fn describe(&self) -> String {
        let one = |name: &str, l: &LimitInForce, unit: &str| {
            let src = match l.source {
                LimitSource::Scenario => "scenario",
                LimitSource::Vehicle => "vehicle",
                LimitSource::Assumed => "assumed",
                LimitSource::PaperPerAxis => "paper per-axis",
            };
            format!("{name} {:.3} {unit} ({src})", l.value)
        };
        [
            one("horizontal speed", &self.horizontal_speed_mps, "m/s"),
            one("climb", &self.climb_speed_mps, "m/s"),
            one("sink", &self.sink_speed_mps, "m/s"),
            one("horizontal acceleration", &self.horizontal_accel_mps2, "m/s^2"),
        ]
        .join(", ")
    }
}
