//! Property tests of the box geometry against brute force (random boxes and segments).

use proptest::prelude::*;
use world::model::geometry::{dist, Aabb, Vec3};

fn point() -> impl Strategy<Value = Vec3> {
    [-30.0f64..30.0, -30.0f64..30.0, -30.0f64..30.0]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, .. ProptestConfig::default() })]

    /// The segment's signed distance is the minimum of the point's signed distance over the
    /// segment. Dense sampling brackets that minimum: it is at most the least sample, and at
    /// least that sample less half a sample spacing times the segment's length (the signed
    /// distance is 1-Lipschitz in the point). Segments start and end inside, outside and across.
    #[test]
    fn segment_signed_distance_is_the_minimum_over_the_segment(
        lo in point(),
        size in [0.5f64..20.0, 0.5f64..20.0, 0.5f64..20.0],
        a in point(),
        b in point(),
    ) {
        let bx = Aabb::new(lo, [lo[0] + size[0], lo[1] + size[1], lo[2] + size[2]]);
        let n = 4000;
        let sampled = (0..=n)
            .map(|i| {
                let t = i as f64 / n as f64;
                bx.signed_distance(&[0, 1, 2].map(|k| a[k] + t * (b[k] - a[k])))
            })
            .fold(f64::INFINITY, f64::min);
        let got = bx.segment_signed_distance(&a, &b);
        let slack = dist(&a, &b) / (2.0 * n as f64) + 1e-9;
        prop_assert!(got <= sampled + 1e-9, "got {got}, a sample has {sampled}");
        prop_assert!(got >= sampled - slack, "got {got}, samples no lower than {sampled} (slack {slack})");
        // The slab test agrees wherever the sign is clear of the boundary.
        if got < -slack {
            prop_assert!(bx.segment_intersects(&a, &b));
        }
        if got > slack {
            prop_assert!(!bx.segment_intersects(&a, &b));
        }
    }
}
