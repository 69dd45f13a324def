//! The coverage metric (`model::cuboids::coverage`) at partial coverage, on cases checked by hand.
//!
//! Until these tests only full coverage was ever asserted, so a `coverage()` that always returned
//! 1.0 would have passed. The set-up makes the footprint exactly one cell: a 60 m cube, cells of
//! 30 m (paper mode, `ceil(60 / 30) = 2` per side), and the camera distance `d` at which
//! `r(d) = 2 d tan(30 deg) = 30 m` (d = 25.98 m). A camera at a cell's centre, at distance `d`,
//! then images exactly that cell: a quarter of the face.

use world::model::camera::{distance_for_footprint, footprint_side};
use world::model::cuboids::{coverage, search_cuboids, SearchCuboid};
use world::model::geometry::{Aabb, Vec3};
use world::scenario::{CuboidMode, Face, ObjectOfInterest};

const FOV: f64 = 60.0;
/// Cuboid depth along the normal: camera distances `[d - 1, d + 1]` (paper mode).
const DEPTH: f64 = 2.0;

fn setup() -> (ObjectOfInterest, Vec<SearchCuboid>, f64) {
    let d = distance_for_footprint(30.0, FOV);
    let obj = ObjectOfInterest { bounds: Aabb::new([0.0; 3], [60.0; 3]), distance: d, faces: vec![Face::PlusX, Face::MinusX] };
    let cubs = search_cuboids(std::slice::from_ref(&obj), FOV, CuboidMode::Paper, DEPTH);
    // 2 x 2 cells on each of the two faces.
    assert_eq!(cubs.len(), 8);
    (obj, cubs, d)
}

/// A camera in front of the +x face (plane x = 60) at distance `delta`, at lateral `(y, z)`.
fn plus_x(delta: f64, y: f64, z: f64) -> Vec3 {
    [60.0 + delta, y, z]
}

fn face_fraction(per_face: &[(usize, Face, f64)], face: Face) -> f64 {
    per_face.iter().find(|(o, f, _)| *o == 0 && *f == face).map(|(_, _, a)| *a).expect("face reported")
}

#[test]
fn two_cells_of_one_face_imaged_give_one_half_of_it() {
    let (obj, cubs, d) = setup();
    assert!((footprint_side(d, FOV) - 30.0).abs() < 1e-9);
    // The two lower cells of +x: footprints [0, 30] x [0, 30] and [30, 60] x [0, 30] in (y, z).
    let cov = coverage(std::slice::from_ref(&obj), &cubs, FOV, &[plus_x(d, 15.0, 15.0), plus_x(d, 45.0, 15.0)]);
    assert!((face_fraction(&cov.per_face, Face::PlusX) - 0.5).abs() < 1e-9, "{cov:?}");
    assert_eq!(face_fraction(&cov.per_face, Face::MinusX), 0.0, "{cov:?}");
    // Half of one of two equal faces: a quarter of the searched area.
    assert!((cov.fraction - 0.25).abs() < 1e-9, "{cov:?}");
}

#[test]
fn one_cell_imaged_twice_counts_once() {
    let (obj, cubs, d) = setup();
    let p = plus_x(d, 15.0, 45.0);
    let cov = coverage(std::slice::from_ref(&obj), &cubs, FOV, &[p, p, plus_x(d, 15.5, 45.0)]);
    // [0, 30] x [30, 60] and the same square shifted by 0.5 m in y: 30.5 x 30 of 3600 m^2.
    assert!((face_fraction(&cov.per_face, Face::PlusX) - 30.5 * 30.0 / 3600.0).abs() < 1e-9, "{cov:?}");
}

#[test]
fn a_camera_outside_every_cuboid_of_a_face_images_nothing_of_it() {
    let (obj, cubs, d) = setup();
    let positions = [
        // 5 m too far (the cuboids span d +- 1 m): it would see the cell, but it is not in a cuboid.
        plus_x(d + 5.0, 15.0, 15.0),
        // Inside a cuboid of -x (plane x = 0): images -x, not +x.
        [-d, 15.0, 15.0],
    ];
    let cov = coverage(std::slice::from_ref(&obj), &cubs, FOV, &positions);
    assert_eq!(face_fraction(&cov.per_face, Face::PlusX), 0.0, "{cov:?}");
    assert!((face_fraction(&cov.per_face, Face::MinusX) - 0.25).abs() < 1e-9, "{cov:?}");
    assert!((cov.fraction - 0.125).abs() < 1e-9, "{cov:?}");
    assert_eq!(coverage(std::slice::from_ref(&obj), &cubs, FOV, &[]).fraction, 0.0);
}

#[test]
fn a_footprint_wider_than_its_cell_is_clipped_to_the_face() {
    let (obj, cubs, d) = setup();
    // At the far side of the cuboid (delta = d + 1) the footprint is r = 30 + 2 tan(30 deg) =
    // 31.15 m, centred on the cell centre (15, 15): [-0.58, 30.58]^2, clipped to the face at 0,
    // so 30.58^2 of the face's 3600 m^2 (0.2597).
    let r = 30.0 + 2.0 * 30f64.to_radians().tan();
    let want = (15.0 + 0.5 * r).powi(2) / 3600.0;
    let cov = coverage(std::slice::from_ref(&obj), &cubs, FOV, &[plus_x(d + 1.0, 15.0, 15.0)]);
    assert!((face_fraction(&cov.per_face, Face::PlusX) - want).abs() < 1e-9, "{cov:?}, want {want}");
    assert!((want - 0.2597).abs() < 1e-4);
}
