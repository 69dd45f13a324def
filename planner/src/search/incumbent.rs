//! Incumbent boxes (docs/formulation.md, "Incumbent boxes"): the reachable boxes of (P2) cut to
//! where a plan can beat the warm start's objective, before the model is built.

use super::epigraph::{epigraph_value, tangent_points};
use super::p2_options::P2Options;
use super::problem::P2Problem;
use world::model::geometry::Aabb;

/// Objective-based bound tightening with a known incumbent objective `j0` (the reduction HiGHS'
/// MIP presolve makes from its cutoff row, done before the model is built so the model is
/// smaller). Every other term of (mission_objective) is bounded below: a distance epigraph by its
/// smallest value over the step's reachable box, the control-change epigraphs by 0, the reward by
/// `-c` for each cuboid some step can reach. So a plan with objective `<= j0` has
/// `(a/T) e_{tau,k} <= j0 + c N - (a/T) sum_{others} min e`, and each tangent `e >= 2 g s - g^2`
/// turns that into a bound on `s = p_{tau,k} - x*_k`. No plan better than the incumbent, and not the
/// incumbent itself, is cut off; the kept tangent points inside the shrunk range are the same, so
/// the model is (P2) restricted to these boxes.
pub(super) fn incumbent_boxes(pb: &P2Problem, opt: &P2Options, reach: &[Aabb], j0: f64) -> Vec<Aabb> {
    let [wa, _, wc] = pb.weights;
    if wa <= 0.0 || !j0.is_finite() {
        return reach.to_vec();
    }
    let w = wa / pb.horizon as f64;
    let reward_cuboids =
        |boxes: &[Aabb]| pb.cuboids.iter().enumerate().filter(|(n, c)| !pb.visited[*n] && boxes.iter().any(|r| r.intersects(c))).count();
    // Every plan at least as good as the incumbent lies in the boxes of the last pass, so only
    // cuboids they meet can pay a reward, and the epigraph floors over them only rise: each pass
    // is valid given the one before. Repeat while the count of cuboids that can pay falls, at
    // most `incumbent_passes` times.
    let mut boxes = reach.to_vec();
    let mut count = reward_cuboids(&boxes);
    for _ in 0..opt.incumbent_passes {
        boxes = incumbent_pass(pb, opt, &boxes, (j0 + wc * count as f64) / w + 1e-6 * (1.0 + j0.abs() / w));
        let now = reward_cuboids(&boxes);
        if now == count {
            break;
        }
        count = now;
    }
    boxes
}

/// One pass of `incumbent_boxes`: `budget` bounds `sum e` (in epigraph units) over all distance
/// epigraphs of a plan at least as good as the incumbent.
fn incumbent_pass(pb: &P2Problem, opt: &P2Options, boxes: &[Aabb], budget: f64) -> Vec<Aabb> {
    // Per (step, axis): the tangent points of the distance epigraph and the epigraph's minimum.
    let mut terms = Vec::with_capacity(boxes.len());
    let mut floor_sum = 0.0;
    for r in boxes {
        let per_axis = [0, 1, 2].map(|k| {
            let (lo, hi) = (r.min[k] - pb.target[k], r.max[k] - pb.target[k]);
            let pts = tangent_points(lo, hi, opt.distance_resolution, opt.tangent_growth);
            let floor = epigraph_value(&pts, 0.0_f64.clamp(lo, hi)).max(0.0);
            (pts, floor)
        });
        floor_sum += per_axis.iter().map(|(_, f)| f).sum::<f64>();
        terms.push(per_axis);
    }
    boxes
        .iter()
        .zip(&terms)
        .map(|(r, per_axis)| {
            let mut b = *r;
            for (k, (pts, floor)) in per_axis.iter().enumerate() {
                let e_max = budget - (floor_sum - floor);
                let (mut s_lo, mut s_hi) = (f64::NEG_INFINITY, f64::INFINITY);
                for &g in pts {
                    // e >= 2 g s - g^2 and e <= e_max
                    let bound = (e_max + g * g) / (2.0 * g);
                    if g > 0.0 {
                        s_hi = s_hi.min(bound);
                    } else if g < 0.0 {
                        s_lo = s_lo.max(bound);
                    }
                }
                let lo = (pb.target[k] + s_lo - 1e-6).max(r.min[k]);
                let hi = (pb.target[k] + s_hi + 1e-6).min(r.max[k]);
                // An empty box means the incumbent is no plan of this model; keep the box.
                if lo <= hi {
                    b.min[k] = lo;
                    b.max[k] = hi;
                }
            }
            b
        })
        .collect()
}
