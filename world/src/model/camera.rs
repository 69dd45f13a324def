//! The camera footprint (camera_model eq.).

/// Side of the square footprint on a surface at distance `d`: `r(d) = 2 d tan(varphi/2)` (camera_model).
pub fn footprint_side(distance: f64, fov_deg: f64) -> f64 {
    2.0 * distance * (fov_deg.to_radians() / 2.0).tan()
}

/// The distance at which the footprint side equals `side` (inverse of `r(d)`).
pub fn distance_for_footprint(side: f64, fov_deg: f64) -> f64 {
    side / (2.0 * (fov_deg.to_radians() / 2.0).tan())
}

#[cfg(test)]
mod tests {
    #[test]
    fn paper_footprints() {
        // Sec. VI-A: d = 27 m, varphi = 60 deg gives about 30 m; Sec. VII: d = 53 m gives about 60 m.
        assert!((super::footprint_side(27.0, 60.0) - 31.1769).abs() < 1e-3);
        assert!((super::footprint_side(53.0, 60.0) - 61.1991).abs() < 1e-3);
        let d = super::distance_for_footprint(30.0, 60.0);
        assert!((super::footprint_side(d, 60.0) - 30.0).abs() < 1e-9);
    }
}
