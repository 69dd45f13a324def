//! A box's faces as half-spaces, shared by the (P2) model and the obstacle separation rows: the
//! support of a box along a face normal, the hull of two boxes, and which side of a face a point is.

use world::model::geometry::{Aabb, Vec3};

/// Sign convention for the obstacle binaries of the two formulations.
pub(super) fn sample_outside(face_sign: f64, axis: usize, offset: f64, p: &Vec3, eps: f64) -> bool {
    face_sign * p[axis] >= offset + eps - 1e-9
}

/// `max_{p in r} sign * p[axis]`.
pub(super) fn support(r: &Aabb, axis: usize, sign: f64) -> f64 {
    if sign > 0.0 {
        r.max[axis]
    } else {
        -r.min[axis]
    }
}

pub(super) fn hull(a: &Aabb, b: &Aabb) -> Aabb {
    Aabb::new([0, 1, 2].map(|k| a.min[k].min(b.min[k])), [0, 1, 2].map(|k| a.max[k].max(b.max[k])))
}
