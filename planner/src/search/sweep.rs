//! Sweep guidance: a distance target `x*` that runs ahead of the UAV along a visiting order of the
//! unvisited cuboids, instead of the paper's static centroid of the nearest one.
//!
//! With `x*` the centroid and the distance applied at every step, each plan ends at rest in the
//! cuboid: on fig5 every cuboid cost about five steps (accelerate, brake to zero, turn). Footprint
//! credit ([`crate::mission::credit`]) only needs the camera to sweep across a cell at the right
//! distance, so the target is a carrot `lead` metres ahead along the polyline UAV -> c1 -> c2 ->
//! ..., the cuboids in a greedy order that prefers staying at one height (rows: a lap round an
//! object rather than a zig-zag up and down each face). The carrot passes a cuboid only where the
//! polyline goes on nearly straight and in line of sight; at a turn it stops past the cuboid, along
//! the face, so the UAV crosses the cell at speed and then turns.

use world::model::geometry::{dist, Vec3};

/// Weight of a height change in the visiting order [m of path per m of height].
pub(crate) const ROW_WEIGHT: f64 = 1.5;
/// Weight of a turn in the visiting order [m of path per unit of `1 - cos(turn)`]: a 90 deg turn
/// from full speed costs about five steps of 15 m, a reversal twice that.
pub(crate) const TURN_WEIGHT: f64 = 80.0;
/// Within this of the first cuboid's depth the UAV is on its row's plane, and the lead-in is over [m].
const ON_ROW_M: f64 = 2.0;
/// A polyline vertex is passed straight on when the turn there is below this angle's cosine (20 deg).
const STRAIGHT_COS: f64 = 0.94;

/// The cost of going from `a` to `b` in the visiting order: the path length `path_m`, plus
/// [`ROW_WEIGHT`] times the height change, plus [`TURN_WEIGHT`] times `1 - cos` of the turn from
/// `heading` (the direction of travel at `a`, if any) to `b`.
pub(crate) fn order_cost(path_m: f64, a: &Vec3, b: &Vec3, heading: Option<&Vec3>) -> f64 {
    let turn = heading.map_or(0.0, |h| {
        let d = [0, 1, 2].map(|k| b[k] - a[k]);
        let (hl, dl) = (dist(h, &[0.0; 3]), dist(&d, &[0.0; 3]));
        if hl < 1e-9 || dl < 1e-9 {
            0.0
        } else {
            1.0 - (0..3).map(|k| h[k] * d[k]).sum::<f64>() / (hl * dl)
        }
    });
    path_m + ROW_WEIGHT * (a[2] - b[2]).abs() + TURN_WEIGHT * turn
}

/// Up to `k` cuboids from `first` on, greedily by [`order_cost`] from the previous one (heading
/// along the leg into it; into `first` from `p`), among `open` (indices into `centres`).
pub(crate) fn greedy_order(p: &Vec3, first: usize, open: &[usize], centres: &[Vec3], k: usize) -> Vec<usize> {
    let mut order = vec![first];
    let mut left: Vec<usize> = open.iter().copied().filter(|&n| n != first).collect();
    let mut from = *p;
    while order.len() < k && !left.is_empty() {
        let last = centres[*order.last().unwrap_or(&first)];
        let heading = [0, 1, 2].map(|k| last[k] - from[k]);
        let (i, _) = left
            .iter()
            .enumerate()
            .map(|(i, &n)| (i, order_cost(dist(&last, &centres[n]), &last, &centres[n], Some(&heading))))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 0.0));
        order.push(left.swap_remove(i));
        from = last;
    }
    order
}

/// The carrot `lead` metres along `p -> points[0] -> points[1] -> ...`, passing a vertex only
/// where the way on turns by less than 20 deg and `clear` holds for the next leg; else `extend_m`
/// at most past that vertex, level and along its face (`axes[i]`, the normal of the vertex's face),
/// and only when the leg into it runs mostly along the face (else the vertex itself). While the first
/// cuboid is farther than `lead`, it is the target itself.
///
/// With `lead_in_m > 0`, while the UAV is still off the first cuboid's row (more than 2 m from its
/// depth), the polyline first runs through the lead-in point [`lead_in`] and on through the first
/// cuboid without stopping: the UAV comes in beside the cell, brakes its approach while it
/// accelerates along the row, and crosses the cell's centre line at speed.
pub fn carrot(
    p: &Vec3,
    points: &[Vec3],
    axes: &[usize],
    lead: f64,
    extend_m: f64,
    lead_in_m: f64,
    clear: impl Fn(&Vec3, &Vec3) -> bool,
) -> Vec3 {
    if let Some(entry) = lead_in(p, points, axes, lead_in_m, &clear) {
        let mut via = vec![entry];
        via.extend_from_slice(points);
        let mut ax = vec![axes.first().copied().unwrap_or(2)];
        ax.extend_from_slice(axes);
        return polyline_carrot(p, &via, &ax, lead, extend_m, clear, true);
    }
    polyline_carrot(p, points, axes, lead, extend_m, clear, false)
}

/// Where an approach to `points[0]` from off its row joins the row: `lead_in_m` before it, back
/// from the direction towards `points[1]` along the face, level. So the UAV reaches the first cell
/// already moving along the row instead of braking to rest in it and accelerating again (with
/// limits per axis (P2_9)-(P2_10) the approach's braking and the row's acceleration overlap for
/// free). `None` when the UAV is on the row, well past the cuboid along it, the way on leaves the
/// height or the face's plane only, or a leg is not clear.
fn lead_in(p: &Vec3, points: &[Vec3], axes: &[usize], lead_in_m: f64, clear: &impl Fn(&Vec3, &Vec3) -> bool) -> Option<Vec3> {
    let (c, next) = (points.first()?, points.get(1)?);
    let axis = axes.first().copied().unwrap_or(2);
    if lead_in_m <= 0.0 || axis == 2 {
        return None;
    }
    // The direction of the row at `c`: towards `next`, along the face and level.
    let mut row = [0, 1, 2].map(|k| next[k] - c[k]);
    row[axis] = 0.0;
    let row_len = dist(&row, &[0.0; 3]);
    if row_len < 1.0 || row[2].abs() > 1.0 {
        return None;
    }
    let u = row.map(|x| x / row_len);
    // Only while the UAV is still off the row's plane, and not yet past `c` along the row.
    let depth = (c[axis] - p[axis]).abs();
    let behind = (0..3).map(|k| (c[k] - p[k]) * u[k]).sum::<f64>();
    if depth <= ON_ROW_M || behind < -lead_in_m {
        return None;
    }
    let entry = [0, 1, 2].map(|k| c[k] - lead_in_m * u[k]);
    (clear(p, &entry) && clear(&entry, c)).then_some(entry)
}

/// [`carrot`] along `points`, passing `points[0]` on whatever the turn when `pass_first` (a lead-in).
fn polyline_carrot(
    p: &Vec3,
    points: &[Vec3],
    axes: &[usize],
    lead: f64,
    extend_m: f64,
    clear: impl Fn(&Vec3, &Vec3) -> bool,
    pass_first: bool,
) -> Vec3 {
    let mut from = *p;
    let mut left = lead;
    for (i, c) in points.iter().enumerate() {
        let seg = [0, 1, 2].map(|k| c[k] - from[k]);
        let len = dist(&from, c);
        if len >= left {
            // Far from the first cuboid its centroid is the target (full speed towards it); the
            // carrot runs ahead only once the UAV is within `lead` of the way on.
            return if i == 0 { *c } else { [0, 1, 2].map(|k| from[k] + seg[k] * left / len) };
        }
        left -= len;
        let straight = (pass_first && i == 0)
            || points.get(i + 1).is_some_and(|next| {
                let out = [0, 1, 2].map(|k| next[k] - c[k]);
                let out_len = dist(c, next);
                let cos = (0..3).map(|k| seg[k] * out[k]).sum::<f64>() / (len * out_len).max(1e-9);
                cos >= STRAIGHT_COS && clear(c, next)
            });
        if !straight {
            // Stop past the vertex along its face and level (a row), if the way in runs mostly
            // along the face; a head-on approach stops at the vertex (overshooting there, towards
            // the face or up and down, images nothing).
            let axis = axes.get(i).copied().unwrap_or(2);
            let mut along = seg;
            along[axis] = 0.0;
            along[2] = 0.0;
            let len_along = dist(&along, &[0.0; 3]);
            if len_along < 1.0 || len_along < seg[axis].abs() {
                return *c;
            }
            let e = left.min(extend_m);
            let t = [0, 1, 2].map(|k| c[k] + e * along[k] / len_along);
            return if clear(c, &t) { t } else { *c };
        }
        from = *c;
    }
    from
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_order_keeps_a_row_before_changing_height() {
        // fig5's -x face and the -y face round its corner, coming along -y: from the lower cell
        // at y = 195 the cell above (30 m up, a 90 deg turn) costs 30 + 45 + 80, the -y face's
        // lower cell (61 m round, a 45 deg turn) 61 + 23.
        let c = [[197.0, 195.0, 15.0], [197.0, 195.0, 45.0], [240.0, 152.0, 15.0]];
        assert_eq!(greedy_order(&[197.0, 225.0, 15.0], 0, &[0, 1, 2], &c, 3), vec![0, 2, 1]);
        // At the end of the lower lap (+y face, going -x), the upper row round the corner ahead
        // (68 m, climbing) beats the cell straight above (30 m, a 90 deg turn): the laps go on
        // the same way round.
        let (a, up, ahead) = ([240.0, 268.0, 15.0], [240.0, 268.0, 45.0], [197.0, 225.0, 45.0]);
        let h = [-1.0, 0.0, 0.0];
        assert!(order_cost(dist(&a, &ahead), &a, &ahead, Some(&h)) < order_cost(dist(&a, &up), &a, &up, Some(&h)));
    }

    #[test]
    fn the_carrot_runs_through_a_row_and_stops_past_a_turn() {
        let open = |_: &Vec3, _: &Vec3| true;
        // A row along y at x = 197, z = 15: straight through the first cuboid to the second.
        let row = [[197.0, 225.0, 15.0], [197.0, 195.0, 15.0]];
        let t = carrot(&[197.0, 240.0, 15.0], &row, &[0, 0], 30.0, 15.0, 0.0, open);
        assert!((t[1] - 210.0).abs() < 1e-9 && t[0] == 197.0 && t[2] == 15.0, "{t:?}");
        // At the end of the row (the next cuboid round the corner) it stops 15 m past the last.
        let turn = [[197.0, 195.0, 15.0], [240.0, 152.0, 15.0]];
        let t = carrot(&[197.0, 205.0, 15.0], &turn, &[0, 1], 30.0, 15.0, 0.0, open);
        assert!((t[1] - 180.0).abs() < 1e-9 && t[0] == 197.0, "{t:?}");
        // Approaching head-on (the leg runs along the normal): the centroid itself.
        let t = carrot(&[150.0, 196.0, 15.0], &turn, &[0, 1], 60.0, 15.0, 0.0, open);
        assert_eq!(t, [197.0, 195.0, 15.0]);
        // On the row the lead-in changes nothing.
        let t = carrot(&[197.0, 205.0, 15.0], &turn, &[0, 1], 30.0, 15.0, 15.0, open);
        assert!((t[1] - 180.0).abs() < 1e-9 && t[0] == 197.0, "{t:?}");
    }

    #[test]
    fn a_head_on_approach_joins_the_row_by_its_lead_in_and_crosses_the_first_cell_at_speed() {
        let open = |_: &Vec3, _: &Vec3| true;
        // fig5's start, west of the -x face, the row going -y from the cell at y = 225.
        let row = [[197.0, 225.0, 15.0], [197.0, 195.0, 15.0]];
        // Far off: the lead-in point, 15 m back along the row (the paper's carrot: the cell itself).
        let far = [60.0, 230.0, 10.0];
        assert_eq!(carrot(&far, &row, &[0, 0], 45.0, 30.0, 15.0, open), [197.0, 240.0, 15.0]);
        assert_eq!(carrot(&far, &row, &[0, 0], 45.0, 30.0, 0.0, open), row[0]);
        // Within the lead of it, still head-on: through the lead-in point and on through the
        // first cell along the row, 45 m of polyline in all; without the lead-in, the cell itself.
        let near = [177.0, 226.0, 15.0];
        let past = 45.0 - dist(&near, &[197.0, 240.0, 15.0]) - 15.0;
        let t = carrot(&near, &row, &[0, 0], 45.0, 30.0, 15.0, open);
        assert!(past > 1.0 && (t[1] - (225.0 - past)).abs() < 1e-9 && t[0] == 197.0 && t[2] == 15.0, "{t:?}");
        assert_eq!(carrot(&near, &row, &[0, 0], 45.0, 30.0, 0.0, open), row[0]);
        // A blocked leg to the lead-in point: no lead-in.
        let shut = |_: &Vec3, b: &Vec3| b[1] != 240.0;
        assert_eq!(carrot(&far, &row, &[0, 0], 45.0, 30.0, 15.0, shut), row[0]);
        // The way on climbs (the next cuboid is above the first): no lead-in.
        let up = [[197.0, 225.0, 15.0], [197.0, 225.0, 45.0]];
        assert_eq!(carrot(&far, &up, &[0, 0], 45.0, 30.0, 15.0, open), up[0]);
    }
}
