//! (P2_5)-(P2_6), obstacle avoidance, for one (step, obstacle) pair in the compact encoding;
//! shared by P2 and the obstacle-aware P1.

use super::box_faces::{hull, sample_outside, support};
use crate::milp::{Milp, Var};
use world::model::geometry::{Aabb, Vec3};

/// One (step, obstacle) pair of the avoidance constraints.
pub struct AvoidancePair<'a> {
    /// The step: constrains `p[tau]` (and `p[tau - 1]` with segments).
    pub tau: usize,
    /// The keep-out box, already grown by the safety margin.
    pub obstacle: &'a Aabb,
    /// Box containing every feasible `p[tau]` (reachable box, or the world without pruning).
    pub here: Aabb,
    /// Box containing every feasible `p[tau - 1]` (the measured position at `tau = 0`).
    pub prev: Aabb,
    /// The measured position `p_0`.
    pub x0: Vec3,
}

/// What [`add_separation`] added.
pub enum Separation {
    /// The swept box cannot meet the obstacle: nothing needed.
    Skipped,
    /// Only one face can separate: imposed without a binary.
    Forced,
    /// One binary `s_l` per face that can separate, `sum_l s_l >= 1`.
    Binaries(Vec<(usize, Var)>),
    /// No face can separate within the boxes: the model is infeasible.
    Impossible,
}

/// (P2_5)-(P2_6) for one (step, obstacle) pair, compact: binaries only for faces that can separate
/// within the boxes, tight big-M from them, and with `segment` the same face for both ends of the
/// segment `p[tau - 1] -> p[tau]` (see docs/formulation.md). Shared by P2 and the obstacle-aware P1.
pub fn add_separation(milp: &mut Milp, p: &[[Var; 3]], pair: &AvoidancePair, eps: f64, segment: bool, prune: bool) -> Separation {
    let (tau, o, here, prev) = (pair.tau, pair.obstacle, pair.here, pair.prev);
    // The segment p_tau -> p_{tau+1} lies in the hull of the two boxes.
    let swept = if segment { hull(&here, &prev) } else { here };
    if prune && !swept.overlaps_open(o) {
        return Separation::Skipped;
    }
    let feasible_faces = |use_prev: bool| -> Vec<usize> {
        o.halfspaces()
            .iter()
            .enumerate()
            .filter(|(_, h)| {
                // Face l can separate iff the farthest reachable point lies beyond it.
                let ok_here = support(&here, h.axis, h.sign) >= h.offset + eps;
                let ok_prev = !use_prev
                    || if tau == 0 {
                        sample_outside(h.sign, h.axis, h.offset, &pair.x0, eps)
                    } else {
                        support(&prev, h.axis, h.sign) >= h.offset + eps
                    };
                ok_here && ok_prev
            })
            .map(|(l, _)| l)
            .collect()
    };
    let mut use_prev = segment;
    let mut faces = feasible_faces(use_prev);
    if faces.is_empty() && tau == 0 && use_prev {
        // The measured position is inside the grown box: keep only the sample check.
        use_prev = false;
        faces = feasible_faces(false);
    }
    if faces.is_empty() {
        return Separation::Impossible;
    }
    let hs = o.halfspaces();
    let forced = faces.len() == 1;
    let mut pick = Vec::new();
    let mut binaries = Vec::new();
    for &l in &faces {
        let h = hs[l];
        let s = if forced { None } else { Some(milp.add_binary(0.0)) };
        let mut rows = vec![(tau, here)];
        if use_prev && tau > 0 {
            rows.push((tau - 1, prev));
        }
        for (step, r) in rows {
            // s = 1  =>  A_{psi,l} p >= B_{psi,l} + eps   (P2_5 with s = 1 - z)
            // Tight big-M: M = B + eps - min_{p in reach} A p.
            let big_m = (h.offset + eps + support(&r, h.axis, -h.sign)).max(0.0);
            match s {
                Some(s) => milp.add_ge(&[(p[step][h.axis], h.sign), (s, -big_m)], h.offset + eps - big_m),
                None => milp.add_ge(&[(p[step][h.axis], h.sign)], h.offset + eps),
            }
        }
        if let Some(s) = s {
            binaries.push((l, s));
            pick.push((s, 1.0));
        }
    }
    if forced {
        Separation::Forced
    } else {
        // (P2_6) with s = 1 - z: at least one face separates.
        milp.add_ge(&pick, 1.0);
        Separation::Binaries(binaries)
    }
}
