//! A global visiting order of the unvisited cuboids, used to choose the distance target `x*` of
//! (mission_objective) instead of the nearest cuboid (the paper's choice, [`VisitOrder::Nearest`]).
//!
//! Greedy nearest-first leaves stragglers: a cuboid skipped at one end of a face or object is
//! flown back to later, across the area. The tour is an open path from the UAV through every
//! searchable cuboid (nearest-neighbour construction, then 2-opt and or-opt moves on collision-free
//! path lengths); its first cuboid is the target. It is re-planned only when the target is visited
//! or dropped, so the target does not flip between ticks.

use serde::{Deserialize, Serialize};

/// How the next distance target is chosen among the searchable cuboids.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum VisitOrder {
    /// The nearest along collision-free paths (the paper's nearest centroid, obstacle-aware).
    Nearest,
    /// The first cuboid of a short open tour through all of them (this module).
    #[default]
    Tour,
}

impl VisitOrder {
    pub fn as_str(self) -> &'static str {
        match self {
            VisitOrder::Nearest => "nearest",
            VisitOrder::Tour => "tour",
        }
    }
}

/// An open tour from the UAV through `n` nodes: `from_start[i]` is the path length from the UAV
/// to node `i`, `between(i, j)` from node `i` to node `j`. Returns the node order.
pub(crate) fn open_tour(from_start: &[f64], between: impl Fn(usize, usize) -> f64) -> Vec<usize> {
    let n = from_start.len();
    if n <= 1 {
        return (0..n).collect();
    }
    // Symmetric costs (the fields are built per target, so d(i, j) and d(j, i) differ by grid
    // error only); a cut-off pair is very long, not infinite, so that the sums stay ordered.
    const CUT_OFF: f64 = 1e7;
    let finite = |d: f64| if d.is_finite() { d } else { CUT_OFF };
    let mut d = vec![0.0; n * n];
    for i in 0..n {
        for j in (i + 1)..n {
            let v = 0.5 * (finite(between(i, j)) + finite(between(j, i)));
            d[i * n + j] = v;
            d[j * n + i] = v;
        }
    }
    let s: Vec<f64> = from_start.iter().map(|&v| finite(v)).collect();
    let dist = |a: usize, b: usize| d[a * n + b];
    // Nearest neighbour from the UAV.
    let mut order = Vec::with_capacity(n);
    let mut left: Vec<bool> = vec![true; n];
    let mut at: Option<usize> = None;
    for _ in 0..n {
        let next = (0..n)
            .filter(|&j| left[j])
            .min_by(|&a, &b| {
                let da = at.map_or(s[a], |i| dist(i, a));
                let db = at.map_or(s[b], |i| dist(i, b));
                da.total_cmp(&db)
            })
            .expect("a node is left");
        left[next] = false;
        order.push(next);
        at = Some(next);
    }
    // Edge cost with `None` for the UAV (as `a`) and for the open end (as `b`, free).
    let c = |a: Option<usize>, b: Option<usize>| match (a, b) {
        (_, None) => 0.0,
        (None, Some(b)) => s[b],
        (Some(a), Some(b)) => dist(a, b),
    };
    // Improve until no move shortens the path by a centimetre; O(n^2) per pass, passes bounded so
    // that a re-plan costs a fixed time.
    for _pass in 0..20 {
        let mut improved = false;
        // 2-opt: reverse order[i..=j]; the open end needs no closing edge.
        for i in 0..n {
            for j in (i + 1)..n {
                let prev = i.checked_sub(1).map(|k| order[k]);
                let next = order.get(j + 1).copied();
                let before = c(prev, Some(order[i])) + c(Some(order[j]), next);
                let after = c(prev, Some(order[j])) + c(Some(order[i]), next);
                if after < before - 1e-2 {
                    order[i..=j].reverse();
                    improved = true;
                }
            }
        }
        // Or-opt: move one node to the cheapest other place.
        for i in 0..n {
            let node = order[i];
            let prev = i.checked_sub(1).map(|k| order[k]);
            let next = order.get(i + 1).copied();
            let gain = c(prev, Some(node)) + c(Some(node), next) - c(prev, next);
            // `rest` is `order` without position i; insert before rest[k] (k = n - 1: at the end).
            let rest = |m: usize| if m < i { order[m] } else { order[m + 1] };
            let mut best: Option<(f64, usize)> = None;
            for k in 0..n {
                if k == i {
                    continue;
                }
                let a = k.checked_sub(1).map(rest);
                let b = (k < n - 1).then(|| rest(k));
                let cost = c(a, Some(node)) + c(Some(node), b) - c(a, b);
                if cost < gain - 1e-2 && best.is_none_or(|(bc, _)| cost < bc) {
                    best = Some((cost, k));
                }
            }
            if let Some((_, k)) = best {
                order.remove(i);
                order.insert(k, node);
                improved = true;
            }
        }
        if !improved {
            break;
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_distance(p: &[f64]) -> impl Fn(usize, usize) -> f64 + '_ {
        move |i, j| (p[i] - p[j]).abs()
    }

    #[test]
    fn a_tour_keeps_the_nearest_first_order_when_it_is_the_shortest() {
        // UAV at 0; nodes at -1, 3, 4, 5, 6. Nearest-first goes -1 then 3..6 (8 m); starting with
        // 3 leaves -1 for a 7 m flight back (3 + 3 + 7 = 13 m). Both ends are near: the tour takes
        // the cheaper order.
        let p = [-1.0, 3.0, 4.0, 5.0, 6.0];
        let from: Vec<f64> = p.iter().map(|x: &f64| x.abs()).collect();
        let order = open_tour(&from, line_distance(&p));
        assert_eq!(order, vec![0, 1, 2, 3, 4]);
    }

    #[test]
    fn the_tour_is_shorter_than_nearest_first_where_greedy_strands_a_node() {
        // UAV at 0; nodes at 1, -2, 4, 8 on a line. Nearest-first: 1, -2 (3), 4 (6), 8 (4) = 14 m.
        // Best open path: -2 first (2), then 1, 4, 8 (3 + 3 + 4) = 12 m.
        let p = [1.0, -2.0, 4.0, 8.0];
        let from: Vec<f64> = p.iter().map(|x: &f64| x.abs()).collect();
        let order = open_tour(&from, line_distance(&p));
        let len: f64 = from[order[0]] + order.windows(2).map(|w| (p[w[0]] - p[w[1]]).abs()).sum::<f64>();
        assert_eq!(len, 12.0, "{order:?}");
        assert_eq!(order[0], 1, "the far-side node first");
    }

    #[test]
    fn every_node_appears_once() {
        let p: Vec<f64> = (0..30).map(|i| ((i * 37) % 101) as f64).collect();
        let from: Vec<f64> = p.iter().map(|x| (x - 50.0).abs()).collect();
        let mut order = open_tour(&from, line_distance(&p));
        order.sort_unstable();
        assert_eq!(order, (0..30).collect::<Vec<_>>());
        assert!(open_tour(&[], |_, _| 0.0).is_empty());
        assert_eq!(open_tour(&[3.0], |_, _| 0.0), vec![0]);
    }
}
