//! The distance target `x*` of a tick (mission_objective): which cuboid is next (the nearest, or
//! the first of a tour) and the point aimed at (its centroid, the carrot towards it, or the sweep's
//! carrot along the cuboids).

use super::*;

impl Mpc {
    /// How far cuboid `n` is from `p` when choosing the target: the collision-free path length,
    /// plus, with sweep guidance, the height change and the turn from the velocity weighted
    /// (`sweep::order_cost`: rows first, laps the same way round).
    pub(super) fn order_cost(&self, n: usize, x: &AgentState) -> f64 {
        let d = self.guidance.path_length(n, &x.position);
        if self.settings.sweep_lead_m > 0.0 {
            let moving = x.velocity.iter().map(|v| v * v).sum::<f64>() > 1.0;
            crate::search::sweep::order_cost(d, &x.position, &self.cuboids[n].centre(), moving.then_some(&x.velocity))
        } else {
            d
        }
    }

    /// `x*` for target cuboid `n`: its centroid (or the carrot towards it when it is out of
    /// sight, `guidance.rs`), or with sweep guidance the carrot `sweep_lead_m` ahead along the
    /// visiting order (`sweep.rs`).
    pub(super) fn sweep_target(&self, n: usize, x: &AgentState, visited: &[bool]) -> Vec3 {
        let t = self.guidance.target_point(n, &x.position);
        if self.settings.sweep_lead_m <= 0.0 || t != self.cuboids[n].centre() || self.face_axes.len() != self.cuboids.len() {
            return t;
        }
        let open: Vec<usize> = (0..self.cuboids.len()).filter(|&m| self.searchable(m, visited)).collect();
        let centres: Vec<Vec3> = self.cuboids.iter().map(|c| c.centre()).collect();
        // A head-on approach joins the first row by a lead-in (`sweep::carrot`), so the row may go
        // either way from the first cuboid: no turn is charged for the leg into it.
        let c = centres[n];
        let axis = self.face_axes[n];
        let lateral = (0..3).filter(|&k| k != axis).map(|k| (c[k] - x.position[k]).powi(2)).sum::<f64>().sqrt();
        let head_on = self.settings.sweep_lead_in_m > 0.0 && (c[axis] - x.position[axis]).abs() > lateral;
        let from = if head_on { c } else { x.position };
        let order = crate::search::sweep::greedy_order(&from, n, &open, &centres, 4);
        let points: Vec<Vec3> = order.iter().map(|&m| centres[m]).collect();
        let axes: Vec<usize> = order.iter().map(|&m| self.face_axes[m]).collect();
        let clear = |a: &Vec3, b: &Vec3| self.guidance.line_of_sight(a, b) && self.bounds.contains(b, 0.0);
        crate::search::sweep::carrot(
            &x.position,
            &points,
            &axes,
            self.settings.sweep_lead_m,
            2.0 * self.agent.axis_speed() * self.agent.dt,
            self.settings.sweep_lead_in_m,
            clear,
        )
    }

    /// The next distance target among the searchable cuboids, by [`MpcSettings::visit_order`]:
    /// the first of a tour through them all, or the nearest (by [`Self::order_cost`], which with
    /// sweep guidance also weighs the climb and the turn).
    pub(super) fn next_target(&self, x: &AgentState, visited: &[bool]) -> Option<usize> {
        let p = &x.position;
        let open: Vec<usize> = (0..self.cuboids.len()).filter(|&n| self.searchable(n, visited)).collect();
        match self.settings.visit_order {
            VisitOrder::Nearest => open.iter().map(|&n| (n, self.order_cost(n, x))).min_by(|a, b| a.1.total_cmp(&b.1)).map(|(n, _)| n),
            VisitOrder::Tour => {
                let from: Vec<f64> = open.iter().map(|&n| self.guidance.path_length(n, p)).collect();
                let between = |i: usize, j: usize| self.guidance.path_length(open[j], &self.search_points[open[i]]);
                open_tour(&from, between).first().map(|&k| open[k])
            }
        }
    }
}
