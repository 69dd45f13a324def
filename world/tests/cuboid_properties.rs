//! Property tests of cuboid generation and of the reachable boxes (random geometry).

use proptest::prelude::*;
use world::model::camera::footprint_side;
use world::model::cuboids::{lateral_axes, search_cuboids};
use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::Aabb;
use world::scenario::{CuboidMode, Face, ObjectOfInterest};

fn faces() -> impl Strategy<Value = Vec<Face>> {
    proptest::sample::subsequence(Face::ALL.to_vec(), 1..=6)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, .. ProptestConfig::default() })]

    /// Cells tile each face exactly, no cell is wider than the footprint, every cuboid sits in
    /// front of its face at the camera distance, and in guaranteed mode every corner of a
    /// cuboid images its whole cell.
    #[test]
    fn cuboids_tile_faces_and_guarantee_the_footprint(
        size in [1.0f64..200.0, 1.0f64..200.0, 1.0f64..200.0],
        distance in 1.0f64..120.0,
        fov in 20.0f64..120.0,
        depth in 0.1f64..10.0,
        faces in faces(),
        guaranteed in proptest::bool::ANY,
    ) {
        let mode = if guaranteed { CuboidMode::Guaranteed } else { CuboidMode::Paper };
        let obj = ObjectOfInterest { bounds: Aabb::new([10.0, 20.0, 0.0], [10.0 + size[0], 20.0 + size[1], size[2]]), distance, faces: faces.clone() };
        let cubs = search_cuboids(std::slice::from_ref(&obj), fov, mode, depth);
        let r = footprint_side(distance, fov);
        for &face in &faces {
            let k = face.axis();
            let (i, j) = lateral_axes(k);
            let mine: Vec<_> = cubs.iter().filter(|c| c.face == face).collect();
            prop_assert!(!mine.is_empty());
            let face_area = size[i] * size[j];
            let cells: f64 = mine.iter().map(|c| (c.cell.max[i] - c.cell.min[i]) * (c.cell.max[j] - c.cell.min[j])).sum();
            prop_assert!((cells - face_area).abs() <= 1e-6 * face_area.max(1.0), "cells {cells} vs face {face_area}");
            let plane = if face.sign() > 0.0 { obj.bounds.max[k] } else { obj.bounds.min[k] };
            for c in &mine {
                for a in [i, j] {
                    prop_assert!(c.cell.max[a] - c.cell.min[a] <= r + 1e-9);
                }
                // In front of the face: distances from the plane along the outward normal.
                let near = (face.sign() * (c.bounds.min[k] - plane)).min(face.sign() * (c.bounds.max[k] - plane));
                let far = (face.sign() * (c.bounds.min[k] - plane)).max(face.sign() * (c.bounds.max[k] - plane));
                prop_assert!(far - near <= depth + 1e-9 && near > 0.0);
                prop_assert!(!c.bounds.overlaps_open(&obj.bounds));
                if guaranteed {
                    prop_assert!((near - distance).abs() < 1e-9);
                    for corner in 0..8 {
                        let p = [0, 1, 2].map(|a| if corner >> a & 1 == 1 { c.bounds.max[a] } else { c.bounds.min[a] });
                        let half = 0.5 * footprint_side(face.sign() * (p[k] - plane), fov);
                        for a in [i, j] {
                            prop_assert!(p[a] - half <= c.cell.min[a] + 1e-7 && p[a] + half >= c.cell.max[a] - 1e-7);
                        }
                    }
                }
            }
        }
    }

    /// The reachable boxes contain every state reached by any control sequence within the
    /// limits, from any state within the limits, and they are tight: full throttle on every axis
    /// (`+u_max`, clipped to the speed limit as the model clips it) reaches the max face of every
    /// step's box, full reverse the min face, within 1e-9 of the box's scale (so infinite or
    /// padded boxes fail).
    #[test]
    fn reachable_boxes_contain_every_feasible_rollout_and_full_throttle_reaches_each_face(
        v0 in [-15.0f64..15.0, -15.0f64..15.0, -15.0f64..15.0],
        raw in proptest::collection::vec([-60.0f64..60.0, -60.0f64..60.0, -60.0f64..60.0], 1..15),
        dt in 0.1f64..2.0,
        mass in 0.5f64..10.0,
        drag in 0.0f64..0.9,
    ) {
        let m = AgentModel::new(dt, mass, drag, 15.0, 20.0);
        let x0 = AgentState { position: [0.0; 3], velocity: v0 };
        let boxes = m.reachable_boxes(&x0, raw.len());
        prop_assert_eq!(boxes.len(), raw.len());
        let mut x = x0;
        for (t, u) in raw.iter().enumerate() {
            let u = m.clip_control(&x, u);
            prop_assert!(u.iter().all(|c| c.abs() <= 20.0 + 1e-9));
            x = m.step(&x, &u);
            prop_assert!(boxes[t].contains(&x.position, 1e-7), "step {t}: {:?} outside {:?}", x.position, boxes[t]);
        }
        // Tightness: the extreme rollouts lie on the faces.
        for sign in [1.0, -1.0] {
            let mut x = x0;
            for (t, b) in boxes.iter().enumerate() {
                let u = m.clip_control(&x, &[sign * m.u_max; 3]);
                x = m.step(&x, &u);
                for k in 0..3 {
                    let face = if sign > 0.0 { b.max[k] } else { b.min[k] };
                    let tol = 1e-9 * (1.0 + b.max[k].abs() + b.min[k].abs());
                    prop_assert!(face.is_finite(), "step {t} axis {k}: face {face}");
                    prop_assert!((x.position[k] - face).abs() <= tol,
                        "step {t} axis {k}: extreme rollout at {} but the box face is at {face} ({:?})", x.position[k], b);
                }
            }
        }
    }
}
