//! The search progress per face ([`interfaces::CoverageSample`]), built from the mission's `V(n)`
//! for whoever watches the mission (the off-board link and its ground station).

use interfaces::{CoverageSample, FaceCoverage, WireBox, MAX_OBJECTS};

use super::visits::Visits;

/// The coverage of `visits` on map `map_version`; `sequence` and `monotonic_ns` are the
/// publisher's. Objects past [`MAX_OBJECTS`] cannot be on a wire map, so none are dropped here.
pub fn coverage_sample(visits: &Visits, map_version: u32, camera_fov_deg: f64) -> CoverageSample {
    let mut c = CoverageSample { map_version, camera_fov_deg, ..Default::default() };
    for (cuboid, visited) in visits.cuboids().iter().zip(visits.flags()) {
        let Some(faces) = c.faces.get_mut(cuboid.object) else { continue };
        let face = &mut faces[cuboid.face as usize];
        let b = &cuboid.bounds;
        face.cuboids = if face.total == 0 {
            WireBox { min: b.min, max: b.max }
        } else {
            WireBox { min: [0, 1, 2].map(|k| face.cuboids.min[k].min(b.min[k])), max: [0, 1, 2].map(|k| face.cuboids.max[k].max(b.max[k])) }
        };
        face.total += 1;
        face.visited += u32::from(*visited);
        c.object_count = c.object_count.max(cuboid.object as u32 + 1).min(MAX_OBJECTS as u32);
    }
    c.cuboids_visited = c.faces.iter().flatten().map(|f: &FaceCoverage| f.visited).sum();
    c.cuboids_total = c.faces.iter().flatten().map(|f| f.total).sum();
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use interfaces::validate::validate_coverage;
    use world::model::cuboids::SearchCuboid;
    use world::model::geometry::Aabb;
    use world::scenario::Face;

    fn cuboid(object: usize, face: Face, x: f64) -> SearchCuboid {
        let bounds = Aabb { min: [x, 0.0, 0.0], max: [x + 1.0, 1.0, 1.0] };
        SearchCuboid { object, face, cell: bounds, bounds, depth_range: [0.0, 1.0] }
    }

    #[test]
    fn faces_count_their_cuboids_and_hold_them_in_one_box() {
        let mut visits = Visits::default();
        visits.replace(vec![cuboid(0, Face::PlusX, 0.0), cuboid(0, Face::PlusX, 4.0), cuboid(1, Face::MinusZ, 9.0)], &[true, false, false]);
        let c = coverage_sample(&visits, 3, 60.0);
        assert_eq!((c.object_count, c.map_version, c.cuboids_visited, c.cuboids_total), (2, 3, 1, 3));
        let plus_x = c.faces[0][1];
        assert_eq!((plus_x.visited, plus_x.total), (1, 2));
        assert_eq!(plus_x.cuboids, WireBox { min: [0.0, 0.0, 0.0], max: [5.0, 1.0, 1.0] });
        assert_eq!((c.faces[1][4].visited, c.faces[1][4].total), (0, 1));
        assert_eq!(c.faces[0][0], FaceCoverage::default());
        let stamped = CoverageSample { sequence: 1, monotonic_ns: 5, ..c };
        assert_eq!(validate_coverage(&stamped, 5), Ok(()));
    }
}
