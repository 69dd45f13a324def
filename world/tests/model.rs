//! The solver-independent model (`world::model`) on hand-checked numbers: box geometry, the agent's
//! dynamics and limits (agent_dynamics, P2_9, P2_10), reachable boxes, search cuboids in both modes
//! (Sec. VI-A, camera_model) and the coverage metric. Each expected value is worked out in the
//! comment beside it, not taken from a run.

use world::model::camera::{distance_for_footprint, footprint_side};
use world::model::cuboids::{coverage, face_rect, lateral_axes, search_cuboids, union_area, SearchCuboid};
use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::{dist, norm, sub, Aabb, Vec3};
use world::scenario::{CuboidMode, Face, ObjectOfInterest};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

fn close3(a: &Vec3, b: &Vec3) -> bool {
    (0..3).all(|k| close(a[k], b[k]))
}

fn boxed() -> Aabb {
    Aabb::new([1.0, 2.0, 3.0], [5.0, 8.0, 13.0])
}

#[test]
fn centre_size_inflated_and_the_six_halfspaces() {
    let b = boxed();
    assert_eq!(b.centre(), [3.0, 5.0, 8.0]);
    assert_eq!(b.size(), [4.0, 6.0, 10.0]);
    assert_eq!(b.inflated(0.5), Aabb::new([0.5, 1.5, 2.5], [5.5, 8.5, 13.5]));
    assert_eq!(b.inflated(-1.0), Aabb::new([2.0, 3.0, 4.0], [4.0, 7.0, 12.0]));
    // Ordered -x, +x, -y, +y, -z, +z: `-p_k <= -min_k`, `p_k <= max_k`.
    let h = b.halfspaces();
    let want_offsets = [-1.0, 5.0, -2.0, 8.0, -3.0, 13.0];
    let want_normals = [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]];
    for l in 0..6 {
        assert_eq!(h[l].offset, want_offsets[l], "face {l}");
        assert_eq!(h[l].normal(), want_normals[l], "face {l}");
        assert_eq!(h[l].axis, l / 2);
    }
    assert_eq!(h[1].lhs(&[4.0, 0.0, 0.0]), 4.0);
    assert_eq!(h[0].lhs(&[4.0, 0.0, 0.0]), -4.0);
}

#[test]
fn containment_with_and_without_tolerance() {
    let b = boxed();
    // On a face: inside (closed), not strictly inside.
    assert!(b.contains(&[5.0, 5.0, 8.0], 0.0));
    assert!(!b.contains_strictly(&[5.0, 5.0, 8.0], 0.0));
    assert!(b.contains_strictly(&[4.9, 5.0, 8.0], 0.0));
    // 0.5 beyond +x: inside only with a tolerance of at least 0.5; likewise beyond -z.
    assert!(!b.contains(&[5.5, 5.0, 8.0], 0.4) && b.contains(&[5.5, 5.0, 8.0], 0.6));
    assert!(!b.contains(&[3.0, 5.0, 2.5], 0.4) && b.contains(&[3.0, 5.0, 2.5], 0.6));
    // Each axis on its own decides.
    for k in 0..3 {
        let mut p = b.centre();
        p[k] = b.max[k] + 1.0;
        assert!(!b.contains(&p, 0.0) && !b.contains_strictly(&p, 0.0), "axis {k} above");
        p[k] = b.min[k] - 1.0;
        assert!(!b.contains(&p, 0.0) && !b.contains_strictly(&p, 0.0), "axis {k} below");
    }
    // Strictly: the tolerance shrinks the box, on both sides.
    assert!(b.contains_strictly(&[4.5, 5.0, 8.0], 0.4) && !b.contains_strictly(&[4.5, 5.0, 8.0], 0.6));
    assert!(b.contains_strictly(&[1.5, 5.0, 8.0], 0.4) && !b.contains_strictly(&[1.5, 5.0, 8.0], 0.6));
    // Exactly on the shrunk face: not strictly inside (1 + 0.5 and 5 - 0.5 are exact).
    assert!(!b.contains_strictly(&[1.5, 5.0, 8.0], 0.5) && !b.contains_strictly(&[4.5, 5.0, 8.0], 0.5));
}

#[test]
fn intersections_touching_overlapping_and_apart() {
    let b = boxed();
    let touching = Aabb::new([5.0, 2.0, 3.0], [7.0, 8.0, 13.0]);
    let overlapping = Aabb::new([4.0, 7.0, 12.0], [9.0, 9.0, 20.0]);
    assert!(b.intersects(&touching) && touching.intersects(&b));
    assert!(!b.overlaps_open(&touching) && !touching.overlaps_open(&b));
    assert!(b.intersects(&overlapping) && b.overlaps_open(&overlapping) && overlapping.overlaps_open(&b));
    assert_eq!(b.intersection(&overlapping), Some(Aabb::new([4.0, 7.0, 12.0], [5.0, 8.0, 13.0])));
    assert_eq!(b.intersection(&touching), Some(Aabb::new([5.0, 2.0, 3.0], [5.0, 8.0, 13.0])), "a flat box");
    for k in 0..3 {
        // Apart along one axis only (on either side).
        let mut above = b;
        above.min[k] = b.max[k] + 1.0;
        above.max[k] = b.max[k] + 2.0;
        let mut below = b;
        below.max[k] = b.min[k] - 1.0;
        below.min[k] = b.min[k] - 2.0;
        for other in [above, below] {
            assert!(!b.intersects(&other) && !other.intersects(&b), "axis {k}");
            assert!(!b.overlaps_open(&other) && !other.overlaps_open(&b), "axis {k}");
            assert_eq!(b.intersection(&other), None, "axis {k}");
        }
    }
}

#[test]
fn distances_to_a_point_and_a_segment() {
    let b = boxed();
    // 3 below -x, inside in y, 4 above +z: 5 m away.
    assert!(close(b.distance_to_point(&[-2.0, 5.0, 17.0]), 5.0));
    assert!(close(b.signed_distance(&[-2.0, 5.0, 17.0]), 5.0));
    assert_eq!(b.distance_to_point(&[2.0, 5.0, 8.0]), 0.0);
    // Inside: minus the depth to the nearest face (x: 1 and 3, y: 1.5 and 4.5, z: 2.5 and 7.5).
    assert!(close(b.signed_distance(&[2.0, 3.5, 5.5]), -1.0));
    assert!(close(b.signed_distance(&[4.0, 6.5, 10.5]), -1.0));
    assert!(close(b.signed_distance(&[3.0, 3.2, 8.0]), -1.2));
    // Segments: through the middle (deepest point at the centre, depth 2 in x), past a face
    // (parallel to +y at 2 m), past an edge (the nearest point of the segment is 3-4-5 from it).
    assert!(close(b.segment_signed_distance(&[-5.0, 5.0, 8.0], &[11.0, 5.0, 8.0]), -2.0));
    assert!(close(b.segment_signed_distance(&[-5.0, 10.0, 8.0], &[11.0, 10.0, 8.0]), 2.0));
    assert!(close(b.segment_signed_distance(&[8.0, 12.0, 0.0], &[8.0, 12.0, 20.0]), 5.0));
    // A segment starting inside near -x and ending outside beyond +y: depth min(x - 1, 8 - y) =
    // min(0.5 + 1.5 t, 3 - 15 t) is largest where both are equal, t = 2.5 / 16.5: 8/11 m.
    assert!(close(b.segment_signed_distance(&[1.5, 5.0, 8.0], &[3.0, 20.0, 8.0]), -8.0 / 11.0));
    // Segments that stop short of the box, or lead away from it: only the segment counts, not
    // the line beyond its ends (whose planes lie at t = 3 and 5, or -2 and -4).
    assert!(close(b.segment_signed_distance(&[-5.0, 5.0, 8.0], &[-3.0, 5.0, 8.0]), 4.0));
    assert!(close(b.segment_signed_distance(&[-3.0, 5.0, 8.0], &[-5.0, 5.0, 8.0]), 4.0));
    assert!(b.segment_intersects(&[-5.0, 5.0, 8.0], &[11.0, 5.0, 8.0]));
    assert!(!b.segment_intersects(&[-5.0, 10.0, 8.0], &[11.0, 10.0, 8.0]));
    // The slab test: backwards through the box; entering and ending inside; ending short of it.
    assert!(b.segment_intersects(&[11.0, 5.0, 8.0], &[-5.0, 5.0, 8.0]));
    assert!(b.segment_intersects(&[-5.0, 5.0, 8.0], &[3.0, 5.0, 8.0]));
    assert!(!b.segment_intersects(&[-5.0, 5.0, 8.0], &[0.0, 5.0, 8.0]));
    // Diagonal in z = 8: x = 2 t, y = 4 + 6 t is in both slabs for t in [0.5, 2/3]; y = 7 + 4 t
    // leaves the y slab (t > 0.25) before it enters the x slab (t = 0.5).
    assert!(b.segment_intersects(&[0.0, 4.0, 8.0], &[2.0, 10.0, 8.0]));
    assert!(!b.segment_intersects(&[0.0, 7.0, 8.0], &[2.0, 11.0, 8.0]));
    // Parallel to a face: above the box, and on its plane (the open box is not entered).
    assert!(!b.segment_intersects(&[-5.0, 5.0, 20.0], &[11.0, 5.0, 20.0]));
    assert!(!b.segment_intersects(&[-5.0, 5.0, 13.0], &[11.0, 5.0, 13.0]));
    assert_eq!(sub(&[5.0, 7.0, 9.0], &[1.0, 2.0, 3.0]), [4.0, 5.0, 6.0]);
    assert_eq!(norm(&[2.0, 3.0, 6.0]), 7.0);
    assert_eq!(dist(&[1.0, 2.0, 3.0], &[3.0, 5.0, 9.0]), 7.0);
}

/// Sec. VII-A: dT = 1 s, m = 3.35 kg, eta = 0.2, v_max = 15 m/s, u_max = 20 N; so phi = 0.8 and
/// gamma = 1/3.35 (one newton for a step changes the speed by 0.2985 m/s).
fn paper_model() -> AgentModel {
    AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0)
}

#[test]
fn clipped_controls_keep_the_force_and_the_speed_limits() {
    let m = paper_model();
    let at = |v: Vec3| AgentState { position: [0.0; 3], velocity: v };
    // At rest every |u| <= 20 N is allowed as it is (phi*0 + gamma*20 = 5.97 <= 15).
    assert_eq!(m.clip_control(&at([0.0; 3]), &[12.0, -7.0, 0.5]), [12.0, -7.0, 0.5]);
    // The force limit (P2_10).
    assert_eq!(m.clip_control(&at([0.0; 3]), &[25.0, -30.0, 20.0]), [20.0, -20.0, 20.0]);
    // The speed limit (P2_9): at v = 14, u <= (15 - 0.8 * 14) * 3.35 = 12.73 N; at v = -14,
    // u >= -12.73 N; the other side is limited by the force alone.
    let u = m.clip_control(&at([14.0, -14.0, 14.0]), &[20.0, -20.0, -20.0]);
    assert!(close3(&u, &[12.73, -12.73, -20.0]), "{u:?}");
    // Over the speed limit (v = 30: phi v = 24 > 15 whatever the force): the closest control is
    // full force against the motion.
    assert_eq!(m.clip_control(&at([30.0, -30.0, 0.0]), &[5.0, 5.0, 5.0]), [-20.0, 20.0, 5.0]);
    // Braking: the control that zeroes the velocity, -phi v / gamma = -0.8 * 5 * 3.35 = -13.4 N.
    let u = m.braking_control(&at([5.0, -5.0, 0.0]));
    assert!(close3(&u, &[-13.4, 13.4, 0.0]), "{u:?}");
    let x = m.step(&at([5.0, -5.0, 0.0]), &u);
    assert!(close3(&x.velocity, &[0.0; 3]), "{:?}", x.velocity);
    // Too fast to stop in one step: full force (8 m/s needs 21.44 N).
    assert_eq!(m.braking_control(&at([10.0, -10.0, 0.0])), [-20.0, 20.0, 0.0]);
    // Clipping keeps the next speed within the limit for controls that would break it.
    for v in [-15.0, -9.0, 0.0, 9.0, 15.0] {
        for u in [-20.0, 20.0] {
            let x = at([v; 3]);
            let next = m.step(&x, &m.clip_control(&x, &[u; 3]));
            assert!(next.velocity.iter().all(|w| w.abs() <= 15.0 + 1e-9), "v {v}, u {u}: {:?}", next.velocity);
        }
    }
}

#[test]
fn rollout_is_the_steps_in_turn() {
    let m = paper_model();
    let x0 = AgentState { position: [1.0, 2.0, 3.0], velocity: [1.0, 0.0, -1.0] };
    let controls = [[3.35, 0.0, 0.0], [0.0, -6.7, 0.0], [0.0, 0.0, 3.35]];
    let states = m.rollout(&x0, &controls);
    assert_eq!(states.len(), 3);
    let mut x = x0;
    for (k, u) in controls.iter().enumerate() {
        x = m.step(&x, u);
        assert_eq!(states[k], x, "step {k}");
    }
    // By hand: v1 = [1.8, 0, -0.8], p1 = [2, 2, 2]; v2 = [1.44, -2, -0.64], p2 = [3.8, 2, 1.2];
    // p3 = [5.24, 0, 0.56].
    assert!(close3(&states[2].position, &[5.24, 0.0, 0.56]), "{:?}", states[2].position);
}

#[test]
fn reachable_boxes_over_the_speed_limit_keep_the_unconstrained_ends() {
    let m = paper_model();
    let a = 20.0 / 3.35; // speed change of full force per step
                         // At v = 30 along +x (twice the limit, after a gust): the fastest decays as 0.8 v - a at best
                         // braking and 0.8 v + a at most, neither can be brought under 15 in one step.
    let x0 = AgentState { position: [0.0; 3], velocity: [30.0, -30.0, 0.0] };
    let b = m.reachable_boxes(&x0, 2);
    assert_eq!(b.len(), 2);
    // p1 = 30 whatever the control (P2_1).
    assert!(close(b[0].min[0], 30.0) && close(b[0].max[0], 30.0));
    assert!(close(b[0].min[1], -30.0) && close(b[0].max[1], -30.0));
    // v1 in [24 - a, 24 - a] on the top end (0.8*30 + a > 15, the constrained top is 15, below
    // the braked 18.03: kept at 18.03) and [24 - a, ...] on the bottom: both ends are 24 - a.
    assert!(close(b[1].max[0], 30.0 + 24.0 - a), "{:?}", b[1]);
    assert!(close(b[1].min[0], 30.0 + 24.0 - a), "{:?}", b[1]);
    assert!(close(b[1].min[1], -30.0 - 24.0 + a), "{:?}", b[1]);
    assert!(close(b[1].max[1], -30.0 - 24.0 + a), "{:?}", b[1]);
    // z from rest: v1 in [-a, a], so p2 in [-a, a].
    assert!(close(b[1].max[2], a) && close(b[1].min[2], -a), "{:?}", b[1]);
    // From rest, within the limit: p3 spans a + 1.8 a each side (v2 = 0.8 a + a).
    let b = m.reachable_boxes(&AgentState::default(), 3);
    for k in 0..3 {
        assert!(close(b[2].max[k], 2.8 * a) && close(b[2].min[k], -2.8 * a), "axis {k}: {:?}", b[2]);
    }
    // At the limit the top speed stays 15: from v = 15, p1 = 15, p2 = 30, p3 = 45.
    let b = m.reachable_boxes(&AgentState { position: [0.0; 3], velocity: [15.0, 0.0, 0.0] }, 3);
    assert!(close(b[2].max[0], 45.0), "{:?}", b[2]);
    // ... and the slowest brakes: v1 = 12 - a, v2 = 0.8 v1 - a; p3 = 15 + v1 + v2.
    let v1 = 12.0 - a;
    assert!(close(b[2].min[0], 15.0 + v1 + 0.8 * v1 - a), "{:?}", b[2]);
}

#[test]
fn the_camera_footprint_and_its_inverse() {
    // r(d) = 2 d tan(30 deg) = 1.1547 d at a 60 deg field of view; 90 deg: r = 2 d.
    assert!(close(footprint_side(10.0, 90.0), 20.0));
    assert!(close(footprint_side(3.0, 60.0), 6.0 / 3.0_f64.sqrt()));
    assert!(close(distance_for_footprint(20.0, 90.0), 10.0));
    assert!(close(distance_for_footprint(6.0 / 3.0_f64.sqrt(), 60.0), 3.0));
}

fn object(min: Vec3, size: Vec3, distance: f64, faces: Vec<Face>) -> ObjectOfInterest {
    ObjectOfInterest { bounds: Aabb::new(min, [min[0] + size[0], min[1] + size[1], min[2] + size[2]]), distance, faces }
}

#[test]
fn guaranteed_cuboids_by_hand() {
    // A 60 x 60 x 30 box at [100, 200, 0], searched from d = 27 m on +x and -x. r(27) = 31.177 m:
    // usable 31.177 - 0.5 = 30.677, so 2 cells along y (30 m) and 1 along z (30 m).
    let o = object([100.0, 200.0, 0.0], [60.0, 60.0, 30.0], 27.0, vec![Face::PlusX, Face::MinusX]);
    let c = search_cuboids(std::slice::from_ref(&o), 60.0, CuboidMode::Guaranteed, 2.0);
    assert_eq!(c.len(), 4);
    let r = footprint_side(27.0, 60.0);
    let w = 0.5 * (r - 30.0); // lateral half-width: the camera may move this far and still see the cell
                              // +x: depth [27, 29] in front of x = 160; cells y [200, 230] then [230, 260], z [0, 30].
    let want = [
        (Face::PlusX, [187.0, 215.0 - w, 15.0 - w], [189.0, 215.0 + w, 15.0 + w], [160.0, 200.0, 0.0], [160.0, 230.0, 30.0]),
        (Face::PlusX, [187.0, 245.0 - w, 15.0 - w], [189.0, 245.0 + w, 15.0 + w], [160.0, 230.0, 0.0], [160.0, 260.0, 30.0]),
        (Face::MinusX, [71.0, 215.0 - w, 15.0 - w], [73.0, 215.0 + w, 15.0 + w], [100.0, 200.0, 0.0], [100.0, 230.0, 30.0]),
        (Face::MinusX, [71.0, 245.0 - w, 15.0 - w], [73.0, 245.0 + w, 15.0 + w], [100.0, 230.0, 0.0], [100.0, 260.0, 30.0]),
    ];
    for (n, (face, lo, hi, cell_lo, cell_hi)) in want.iter().enumerate() {
        let got: &SearchCuboid = &c[n];
        assert_eq!((got.object, got.face), (0, *face), "cuboid {n}");
        assert!(close3(&got.bounds.min, lo) && close3(&got.bounds.max, hi), "cuboid {n}: {:?}", got.bounds);
        assert!(close3(&got.cell.min, cell_lo) && close3(&got.cell.max, cell_hi), "cuboid {n}: cell {:?}", got.cell);
        assert_eq!(got.depth_range, [27.0, 29.0]);
        assert!(close3(&got.centroid(), &got.bounds.centre()));
        assert_ne!(got.centroid(), [0.0; 3]);
    }
}

#[test]
fn paper_cuboids_by_hand() {
    // Paper mode: cuboids span their cell, depth centred on d, never closer than d/2.
    let o = object([100.0, 200.0, 0.0], [60.0, 60.0, 30.0], 27.0, vec![Face::PlusY]);
    let c = search_cuboids(std::slice::from_ref(&o), 60.0, CuboidMode::Paper, 2.0);
    // r = 31.18 m: 2 cells along x, 1 along z; +y plane y = 260, depth [26, 28].
    assert_eq!(c.len(), 2);
    assert!(close3(&c[0].bounds.min, &[100.0, 286.0, 0.0]) && close3(&c[0].bounds.max, &[130.0, 288.0, 30.0]), "{:?}", c[0].bounds);
    assert!(close3(&c[1].bounds.min, &[130.0, 286.0, 0.0]) && close3(&c[1].bounds.max, &[160.0, 288.0, 30.0]), "{:?}", c[1].bounds);
    assert_eq!(c[0].depth_range, [26.0, 28.0]);
    // A depth of 30 m would reach 12 m from the face: held at d/2 = 13.5 m, far side d + 15 = 42.
    let deep = search_cuboids(std::slice::from_ref(&o), 60.0, CuboidMode::Paper, 30.0);
    assert_eq!(deep[0].depth_range, [13.5, 42.0]);
    assert!(close(deep[0].bounds.min[1], 273.5) && close(deep[0].bounds.max[1], 302.0), "{:?}", deep[0].bounds);
    // -z (below the object): the cuboid lies under the face plane z = 0.
    let under = object([0.0, 0.0, 50.0], [30.0, 30.0, 10.0], 20.0, vec![Face::MinusZ]);
    let c = search_cuboids(std::slice::from_ref(&under), 90.0, CuboidMode::Paper, 4.0);
    // r(20) at 90 deg = 40 m: 1 cell; depth [18, 22] below z = 50.
    assert_eq!(c.len(), 1);
    assert!(close3(&c[0].bounds.min, &[0.0, 0.0, 28.0]) && close3(&c[0].bounds.max, &[30.0, 30.0, 32.0]), "{:?}", c[0].bounds);
}

#[test]
fn cell_counts_at_the_footprint_and_below_the_tolerance() {
    // A footprint of exactly 30 m on a 60 m face: the paper's ceil(60/30) = 2 cells (the slack
    // keeps a rounding error from making it 3); guaranteed mode wants 0.5 m of play, so 3.
    let d = distance_for_footprint(30.0, 60.0);
    let o = object([0.0; 3], [60.0, 60.0, 60.0], d, vec![Face::PlusZ]);
    assert_eq!(search_cuboids(std::slice::from_ref(&o), 60.0, CuboidMode::Paper, 2.0).len(), 4);
    assert_eq!(search_cuboids(std::slice::from_ref(&o), 60.0, CuboidMode::Guaranteed, 2.0).len(), 9);
    // A footprint of 0.8 m keeps half of itself (0.4 m, more than 0.8 - 0.5): a 2 m face is 5 cells.
    let d = distance_for_footprint(0.8, 60.0);
    let tiny = object([0.0; 3], [2.0, 0.4, 1.0], d, vec![Face::PlusZ]);
    let c = search_cuboids(std::slice::from_ref(&tiny), 60.0, CuboidMode::Guaranteed, 0.1);
    assert_eq!(c.len(), 5, "5 x 1 cells");
    assert!(c.iter().all(|c| close(c.cell.size()[0], 0.4) && close(c.cell.size()[1], 0.4)));
}

#[test]
fn face_rectangles_and_lateral_axes() {
    let b = boxed();
    assert_eq!(face_rect(&b, Face::PlusX), Aabb::new([5.0, 2.0, 3.0], [5.0, 8.0, 13.0]));
    assert_eq!(face_rect(&b, Face::MinusY), Aabb::new([1.0, 2.0, 3.0], [5.0, 2.0, 13.0]));
    assert_eq!(face_rect(&b, Face::PlusZ), Aabb::new([1.0, 2.0, 13.0], [5.0, 8.0, 13.0]));
    assert_eq!([lateral_axes(0), lateral_axes(1), lateral_axes(2)], [(1, 2), (0, 2), (0, 1)]);
    assert!(close(union_area(&[[0.0, 2.0, 0.0, 2.0], [1.0, 3.0, 1.0, 3.0], [10.0, 11.0, 0.0, 0.5]]), 7.5));
    assert_eq!(union_area(&[]), 0.0);
}

#[test]
fn coverage_by_hand_at_partial_and_full_coverage() {
    // A 30 x 30 face (+x of a box at [100, 200, 0], so x = 130) searched from d = 15 m at 90 deg:
    // r(15) = 30 m, one cell; guaranteed mode uses usable 29.5 m, so 2 x 2 cells of 15 m, each
    // cuboid at depth [15, 16] and +-7.5 m around its cell's centre.
    let o = object([100.0, 200.0, 0.0], [30.0, 30.0, 30.0], 15.0, vec![Face::PlusX, Face::PlusY]);
    let c = search_cuboids(std::slice::from_ref(&o), 90.0, CuboidMode::Guaranteed, 1.0);
    assert_eq!(c.len(), 8);
    // No position: nothing imaged.
    let none = coverage(std::slice::from_ref(&o), &c, 90.0, &[]);
    assert_eq!(none.fraction, 0.0);
    // One position in the +x cuboid of cell y [200, 215], z [0, 15], at the centre of its
    // cell and 15 m out: footprint 30 m, clipped to the face: y [200, 222.5] x z [0, 22.5] =
    // 22.5^2 = 506.25 of the face's 900 m^2 (0.5625); the +y face stays dark.
    let p = [145.0, 207.5, 7.5];
    let one = coverage(std::slice::from_ref(&o), &c, 90.0, &[p]);
    assert!(close(one.per_face[0].2, 506.25 / 900.0), "{:?}", one.per_face);
    assert_eq!(one.per_face[1].2, 0.0, "the +y face is not seen from a +x cuboid");
    assert!(close(one.fraction, 506.25 / 1800.0), "{}", one.fraction);
    // The same position, but not in a cuboid (1 m further out than its depth range): not counted.
    let out = coverage(std::slice::from_ref(&o), &c, 90.0, &[[147.0, 207.5, 7.5]]);
    assert_eq!(out.fraction, 0.0);
    // Half the +x face: the two cells at z [0, 15] from 15 m, each print 30 m wide clipped, union
    // y [200, 230] x z [0, 22.5] = 675 m^2 (0.75); add the two at z [15, 30]: the whole face.
    let low = [[145.0, 207.5, 7.5], [145.0, 222.5, 7.5]];
    let half = coverage(std::slice::from_ref(&o), &c, 90.0, &low);
    assert!(close(half.per_face[0].2, 0.75), "{:?}", half.per_face);
    let all = [low[0], low[1], [145.0, 207.5, 22.5], [145.0, 222.5, 22.5]];
    let full = coverage(std::slice::from_ref(&o), &c, 90.0, &all);
    assert!(close(full.per_face[0].2, 1.0) && close(full.fraction, 0.5), "{:?}", full);
    // The same world lifted 10 m (a face not starting at z = 0): the same fractions.
    let lift = |p: &Vec3| [p[0], p[1], p[2] + 10.0];
    let high = object([100.0, 200.0, 10.0], [30.0, 30.0, 30.0], 15.0, vec![Face::PlusX, Face::PlusY]);
    let hc = search_cuboids(std::slice::from_ref(&high), 90.0, CuboidMode::Guaranteed, 1.0);
    let lifted = coverage(std::slice::from_ref(&high), &hc, 90.0, &[lift(&p)]);
    assert!(close(lifted.per_face[0].2, 506.25 / 900.0) && close(lifted.fraction, 506.25 / 1800.0), "{:?}", lifted);
    // No searched face at all: nothing to image, fully covered.
    let bare = object([0.0; 3], [1.0; 3], 5.0, Vec::new());
    assert_eq!(coverage(&[bare], &[], 90.0, &[[0.0; 3]]).fraction, 1.0);
}

#[test]
fn coverage_counts_only_the_cuboids_of_the_face_and_object() {
    // Two objects side by side with their -x faces in the same plane x = 100; the second
    // object's cuboid holds the position, so only the second object's face is imaged.
    let a = object([100.0, 0.0, 0.0], [30.0, 30.0, 30.0], 15.0, vec![Face::MinusX]);
    let b = object([100.0, 30.0, 0.0], [30.0, 30.0, 30.0], 15.0, vec![Face::MinusX]);
    let objs = [a, b];
    let c = search_cuboids(&objs, 90.0, CuboidMode::Guaranteed, 1.0);
    // Cell y [30, 45], z [0, 15] of b: centre y 37.5, z 7.5; 15 m out along -x: x = 85.
    let p = [85.0, 37.5, 7.5];
    assert!(c.iter().any(|c| c.object == 1 && c.bounds.contains(&p, 0.0)));
    let cov = coverage(&objs, &c, 90.0, &[p]);
    assert_eq!(cov.per_face[0].2, 0.0, "{:?}", cov.per_face);
    // b: y [30, 52.5] x z [0, 22.5] = 506.25 of 900.
    assert!(close(cov.per_face[1].2, 506.25 / 900.0), "{:?}", cov.per_face);
}

#[test]
fn the_search_cuboid_bound_counts_all_objects_and_names_the_first_largest() {
    use world::model::cuboids::cuboid_count;
    use world::scenario::{check_search_cuboids, MAX_SEARCH_CUBOIDS};
    let at = |distance| object([100.0, 200.0, 0.0], [60.0, 60.0, 30.0], distance, vec![Face::PlusX, Face::MinusX]);
    let count = |distance| cuboid_count(&at(distance), 60.0, CuboidMode::Guaranteed);
    assert_eq!(count(27.0), 4, "as guaranteed_cuboids_by_hand makes them");
    // A distance at which one object alone fits the bound and two do not.
    let d = (1..200)
        .map(|i| 0.1 * i as f64)
        .find(|d| (MAX_SEARCH_CUBOIDS / 2 + 1..=MAX_SEARCH_CUBOIDS).contains(&count(*d)))
        .expect("such a distance");
    assert_eq!(check_search_cuboids(&[at(27.0), at(d)], 60.0), Ok(()));
    let e = check_search_cuboids(&[at(27.0), at(d), at(d)], 60.0).expect_err("two of them need more than the bound");
    assert_eq!((e.object, e.count, e.total), (1, count(d), 4 + 2 * count(d)), "the first of the two largest");
    assert!(close(e.footprint, footprint_side(d, 60.0)) && close(e.distance, d));
    let text = e.to_string();
    assert!(text.contains(&format!("this object needs {} search cuboids and all objects {}", count(d), 4 + 2 * count(d))), "{text}");
}
