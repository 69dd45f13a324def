//! Bounded-error linear treatment of the squared terms of (mission_objective).
//!
//! HiGHS cannot solve MIQPs, so each scalar square `s^2` becomes an epigraph variable `e` with
//! tangent planes `e >= 2 g s - g^2` at points `g`. The epigraph under-estimates `s^2`; between
//! neighbouring tangent points `g_i < g_{i+1}` the gap is at most `(g_{i+1} - g_i)^2 / 4` (at the
//! midpoint), so the error of every term is bounded by the widest spacing inside the range the
//! variable can take. The points are spaced geometrically (dense near 0, where the planner
//! needs precision to enter a cuboid, wide far away, where only the direction matters).

/// Tangent points covering `[lo, hi]`: 0, then +-`first`, growing by `growth` outwards until past
/// the range. Between `g` and `growth * g` the under-estimate is at most `((growth - 1) g)^2 / 4`,
/// a fraction `(growth - 1)^2 / (growth + 1)^2` of `s^2` at the midpoint (1/9 for 2, 1/4 for 3).
pub(crate) fn tangent_points(lo: f64, hi: f64, first: f64, growth: f64) -> Vec<f64> {
    let mut pts = vec![0.0];
    let mut g = first;
    // Positive side, up to the first point beyond `hi`.
    if hi > 0.0 {
        loop {
            pts.push(g);
            if g >= hi {
                break;
            }
            g *= growth;
        }
    }
    let mut g = first;
    if lo < 0.0 {
        loop {
            pts.push(-g);
            if -g <= lo {
                break;
            }
            g *= growth;
        }
    }
    pts.sort_by(f64::total_cmp);
    // Points beyond the range add rows without tightening anything inside it: keep only the
    // nearest one on each side (the bound of `max_error` over [lo, hi] is unchanged).
    let below = pts.iter().rposition(|g| *g <= lo);
    let above = pts.iter().position(|g| *g >= hi);
    let first = below.unwrap_or(0);
    let last = above.unwrap_or(pts.len() - 1);
    pts[first..=last].to_vec()
}

/// Largest under-estimate of `s^2` by the tangents `pts` for `s` in `[lo, hi]`.
pub(crate) fn max_error(pts: &[f64], lo: f64, hi: f64) -> f64 {
    let mut err: f64 = 0.0;
    for w in pts.windows(2) {
        // Only intervals that meet [lo, hi] matter.
        if w[1] < lo || w[0] > hi {
            continue;
        }
        let a = w[0].max(lo);
        let b = w[1].min(hi);
        // Gap s^2 - max(tangent_a, tangent_b) peaks at the crossing (w0 + w1)/2, clipped to [a, b].
        let s = (0.5 * (w[0] + w[1])).clamp(a, b);
        let t = (2.0 * w[0] * s - w[0] * w[0]).max(2.0 * w[1] * s - w[1] * w[1]);
        err = err.max(s * s - t);
    }
    // Beyond the outermost points the single tangent diverges; the points always cover the range.
    err
}

/// Epigraph value for `s`: the largest tangent (what the LP sets `e` to at the optimum).
pub(crate) fn epigraph_value(pts: &[f64], s: f64) -> f64 {
    pts.iter().map(|g| 2.0 * g * s - g * g).fold(f64::NEG_INFINITY, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_bound_holds_on_a_grid() {
        let pts = tangent_points(-37.0, 150.0, 0.25, 2.0);
        let bound = max_error(&pts, -37.0, 150.0);
        let mut worst: f64 = 0.0;
        for i in 0..=18700 {
            let s = -37.0 + i as f64 * 0.01;
            let gap = s * s - epigraph_value(&pts, s);
            assert!(gap >= -1e-9);
            worst = worst.max(gap);
        }
        assert!(worst <= bound + 1e-9, "{worst} > {bound}");
        // A range away from 0 keeps only the points that matter, with the same bound.
        let far = tangent_points(40.0, 90.0, 0.25, 2.0);
        assert_eq!(far, vec![32.0, 64.0, 128.0]);
        let mut all = vec![0.0];
        let mut g = 0.25;
        while g < 200.0 {
            all.push(g);
            g *= 2.0;
        }
        assert!((max_error(&far, 40.0, 90.0) - max_error(&all, 40.0, 90.0)).abs() < 1e-9);
        // Near zero the estimate is tight: any |s| <= 0.125 costs nothing more than s = 0.
        assert!(epigraph_value(&pts, 0.1) - epigraph_value(&pts, 0.0) < 1e-12);
        assert!((epigraph_value(&pts, 0.25) - 0.0625).abs() < 1e-12);
    }

    #[test]
    fn tangent_points_by_hand() {
        // (-37, 150) from 0.25 doubling: up to 256 (the first >= 150) and down to -64 (the first <= -37).
        let mut want: Vec<f64> = (0..9).rev().map(|i| -0.25 * 2f64.powi(i)).collect();
        want.push(0.0);
        want.extend((0..11).map(|i| 0.25 * 2f64.powi(i)));
        assert_eq!(tangent_points(-37.0, 150.0, 0.25, 2.0), want);
        // Growth 3, a symmetric range: the first point beyond 10 on each side is 27.
        assert_eq!(tangent_points(-10.0, 10.0, 1.0, 3.0), vec![-27.0, -9.0, -3.0, -1.0, 0.0, 1.0, 3.0, 9.0, 27.0]);
        // One-sided ranges: nothing on the side the range does not reach.
        assert_eq!(tangent_points(0.0, 3.0, 1.0, 2.0), vec![0.0, 1.0, 2.0, 4.0]);
        assert_eq!(tangent_points(-3.0, 0.0, 1.0, 2.0), vec![-4.0, -2.0, -1.0, 0.0]);
        // Entirely below zero: only the nearest point above the range is kept (here -2 >= -2.5).
        assert_eq!(tangent_points(-7.0, -2.5, 1.0, 2.0), vec![-8.0, -4.0, -2.0]);
        // A point range at 0: the single tangent at 0 is exact there.
        assert_eq!(tangent_points(0.0, 0.0, 1.0, 2.0), vec![0.0]);
    }

    #[test]
    fn max_error_by_hand() {
        // Between tangents at g and h the gap s^2 - max(2 g s - g^2, 2 h s - h^2) peaks at the
        // midpoint at (h - g)^2 / 4.
        assert_eq!(max_error(&[0.0, 1.0], 0.0, 1.0), 0.25);
        let pts = [-6.0, -2.0, 0.0, 3.0];
        // Whole range: the widest spacing, [-6, -2]: 16 / 4 = 4.
        assert_eq!(max_error(&pts, -6.0, 3.0), 4.0);
        // Clipped to [-3, 3]: on [-3, -2] the worst is s = -3: 9 - max(0, 8) = 1; [-2, 0]: 1;
        // [0, 3]: 9 / 4 = 2.25.
        assert_eq!(max_error(&pts, -3.0, 3.0), 2.25);
        // Only [-6, -2] meets [-6, -2.5]; its midpoint -4 is inside: 16 - 12 = 4.
        assert_eq!(max_error(&pts, -6.0, -2.5), 4.0);
        // [0, 0.5] meets only [0, 3]: at s = 0.5, 0.25 - max(0, 3 - 9) = 0.25.
        assert_eq!(max_error(&pts, 0.0, 0.5), 0.25);
        // At the tangent points themselves the estimate is exact.
        assert_eq!(max_error(&pts, 3.0, 3.0), 0.0);
        // An interval away from 0 with ends summing below 2, where a wrong lower tangent could
        // exceed the square at the crossing s = 0.75: 0.5625 - max(0.5, 0.5) = 0.0625.
        assert_eq!(max_error(&[0.5, 1.0], 0.5, 1.0), 0.0625);
    }

    #[test]
    fn epigraph_value_is_the_largest_tangent() {
        let pts = [-2.0, 0.0, 3.0];
        // s = 1: tangents -8, 0, -3; s = 2.5: -14, 0, 6; s = -3: 8, 0, -27.
        assert_eq!(epigraph_value(&pts, 1.0), 0.0);
        assert_eq!(epigraph_value(&pts, 2.5), 6.0);
        assert_eq!(epigraph_value(&pts, -3.0), 8.0);
        // On a tangent point it equals the square.
        assert_eq!(epigraph_value(&pts, 3.0), 9.0);
        assert_eq!(epigraph_value(&pts, -2.0), 4.0);
    }
}
