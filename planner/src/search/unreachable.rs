//! Why the search gives up on a cuboid, and the point of a cuboid it aims at.

use std::fmt;

use world::model::geometry::{dist, Aabb, Vec3};

/// Why the search gave up on a cuboid. Kept typed through the mission; turned into text only in
/// reports (the process report, the summary JSON, printed notes) by [`fmt::Display`].
#[derive(Clone, Debug, PartialEq)]
pub enum Unreachable {
    /// No free point of the cuboid lies inside the surveillance area (or above the ground).
    OutsideArea,
    /// The cuboid's centre is inside this keep-out box (grown by the safety margin), named by its
    /// corners: a map numbers only the boxes it has revealed, so an index would not name the
    /// scenario's box.
    InsideKeepOut { keep_out: String },
    /// Every sampled point of the cuboid is inside some keep-out box.
    CoveredByKeepOut,
    /// The guidance grid has no collision-free path to it from the UAV's position.
    NoPath,
    /// The committed target came no metre closer along its path for this many ticks.
    Stalled { ticks: usize },
    /// The cuboid's centre is inside a keep-out box, and the UAV held still at its search point
    /// (the nearest free point) for this many ticks without the cell being imaged from there: the
    /// part of the cell it does not see is seen only from inside the box.
    NotImagedFromSearchPoint { ticks: usize },
}

impl fmt::Display for Unreachable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unreachable::OutsideArea => f.write_str("outside the surveillance area (or below the ground)"),
            Unreachable::InsideKeepOut { keep_out } => write!(f, "inside {keep_out} (grown by the safety margin)"),
            Unreachable::CoveredByKeepOut => f.write_str("covered by keep-out boxes"),
            Unreachable::NoPath => f.write_str("no collision-free path from the UAV's position"),
            Unreachable::Stalled { ticks } => write!(f, "not reached: no progress towards it for {ticks} ticks"),
            Unreachable::NotImagedFromSearchPoint { ticks } => {
                write!(f, "its centre is in a keep-out box, and {ticks} ticks at rest at its nearest free point did not image the cell")
            }
        }
    }
}

/// A point of cuboid `c` outside every grown keep-out box and inside `bounds`, nearest its
/// centroid (the centroid itself when free); else why the cuboid cannot be searched.
pub(super) fn search_point(c: &Aabb, keep_out: &[Aabb], bounds: &Aabb, keep_out_labels: &[String]) -> Result<Vec3, Unreachable> {
    let free = |p: &Vec3| bounds.contains(p, 0.0) && !keep_out.iter().any(|o| o.contains(p, 1e-6));
    let centre = c.centre();
    if free(&centre) {
        return Ok(centre);
    }
    let best = c.grid_points(6).filter(free).map(|p| (dist(&p, &centre), p)).min_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((_, p)) = best {
        return Ok(p);
    }
    if !bounds.intersects(c) {
        return Err(Unreachable::OutsideArea);
    }
    match keep_out.iter().position(|o| o.contains(&centre, 1e-6)) {
        Some(i) => {
            Err(Unreachable::InsideKeepOut { keep_out: keep_out_labels.get(i).cloned().unwrap_or_else(|| format!("keep-out box {i}")) })
        }
        None => Err(Unreachable::CoveredByKeepOut),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(min: Vec3, max: Vec3) -> Aabb {
        Aabb { min, max }
    }

    #[test]
    fn a_free_centre_is_the_search_point_and_a_covered_cuboid_names_its_box() {
        let bounds = cube([0.0; 3], [100.0; 3]);
        let c = cube([10.0, 10.0, 10.0], [20.0, 20.0, 20.0]);
        assert_eq!(search_point(&c, &[], &bounds, &[]), Ok([15.0; 3]));
        // A box over the centre only: the nearest free grid point of the cuboid is taken.
        let centre_box = cube([14.0, 14.0, 14.0], [16.0, 16.0, 16.0]);
        let p = search_point(&c, &[centre_box], &bounds, &[]).unwrap();
        assert!(!centre_box.contains(&p, 1e-6) && c.contains(&p, 0.0), "{p:?}");
        // A box over all of it: the reason names that box by its label.
        let over = cube([5.0; 3], [25.0; 3]);
        let why = search_point(&c, &[over], &bounds, &["the obstacle A".to_string()]).unwrap_err();
        assert_eq!(why, Unreachable::InsideKeepOut { keep_out: "the obstacle A".into() });
        assert_eq!(why.to_string(), "inside the obstacle A (grown by the safety margin)");
        let outside = cube([200.0; 3], [210.0; 3]);
        assert_eq!(search_point(&outside, &[], &bounds, &[]), Err(Unreachable::OutsideArea));
    }
}
