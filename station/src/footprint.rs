//! Where the camera is looking: the face whose search band holds the vehicle, and the square the
//! camera images on it, of side `r(d) = 2 d tan(varphi / 2)` at distance `d` (camera_model eq.).

use interfaces::{CoverageSample, MapSample};

/// The imaged square on an object's face: its four corners in order [m, ENU].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    pub object: usize,
    /// Wire order, `interfaces::FACE_NAMES`.
    pub face: usize,
    pub distance_m: f64,
    pub corners: [[f64; 3]; 4],
}

/// The footprint of a vehicle at `p`: on the first face (object, then face order) whose search
/// cuboids' box holds `p` (within `slack_m`), if any.
pub fn footprint(p: [f64; 3], map: &MapSample, coverage: &CoverageSample, slack_m: f64) -> Option<Footprint> {
    let objects = (coverage.object_count.min(map.object_count) as usize).min(map.objects.len());
    for object in 0..objects {
        for face in 0..6 {
            let f = &coverage.faces[object][face];
            let inside = (0..3).all(|k| p[k] >= f.cuboids.min[k] - slack_m && p[k] <= f.cuboids.max[k] + slack_m);
            if f.total == 0 || !inside {
                continue;
            }
            let bounds = &map.objects[object].bounds;
            let axis = face / 2;
            let plane = if face % 2 == 0 { bounds.min[axis] } else { bounds.max[axis] };
            let distance_m = (p[axis] - plane).abs();
            let half = distance_m * (coverage.camera_fov_deg.to_radians() / 2.0).tan();
            let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
            let corner = |da: f64, db: f64| {
                let mut c = p;
                c[axis] = plane;
                c[a] += da;
                c[b] += db;
                c
            };
            let corners = [corner(-half, -half), corner(half, -half), corner(half, half), corner(-half, half)];
            return Some(Footprint { object, face, distance_m, corners });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use interfaces::{FaceCoverage, WireBox, WireObject};

    #[test]
    fn the_footprint_lies_on_the_face_in_front_of_the_vehicle_with_the_cameras_size() {
        let mut map = MapSample { object_count: 1, ..Default::default() };
        map.objects[0] =
            WireObject { bounds: WireBox { min: [0.0; 3], max: [10.0; 3] }, search_distance: 27.0, face_mask: 0b11, searched_mask: 0 };
        let mut cov = CoverageSample { object_count: 1, camera_fov_deg: 60.0, ..Default::default() };
        // The +x face's band: 20 to 34 m in front of it.
        cov.faces[0][1] = FaceCoverage { cuboids: WireBox { min: [30.0, 0.0, 0.0], max: [44.0, 10.0, 10.0] }, visited: 0, total: 4 };
        let f = footprint([37.0, 5.0, 5.0], &map, &cov, 0.0).expect("in the band");
        assert_eq!((f.object, f.face), (0, 1));
        assert!((f.distance_m - 27.0).abs() < 1e-12);
        // Paper, Sec. VI-A: 27 m at 60 deg images a square of about 31.18 m.
        let side = f.corners[1][1] - f.corners[0][1];
        assert!((side - 31.1769).abs() < 1e-3, "{side}");
        assert!(f.corners.iter().all(|c| c[0] == 10.0), "on the face plane x = 10");
        assert_eq!(footprint([5.0, 5.0, 30.0], &map, &cov, 0.5), None, "above the object: in no band");
    }
}
