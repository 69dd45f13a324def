//! Axis-aligned boxes, the representation of every object, obstacle and search cuboid (Sec. IV-C).

use serde::Serialize;

/// A 3D point or vector in the planner's world frame (x east, y north, z up; metres).
pub type Vec3 = [f64; 3];

/// An axis-aligned rectangular cuboid `{p : min <= p <= max}`.
///
/// The paper writes a cuboid as `A p <= B` with one row per face and outward normals (Sec. IV-C);
/// [`Aabb::halfspaces`] gives exactly that form, and the formulations use it face by face.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

/// One face of a cuboid as a half-space `normal . p <= offset`, `normal` the outward unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfSpace {
    /// Axis of the normal (0 = x, 1 = y, 2 = z).
    pub axis: usize,
    /// +1 for the `+axis` face (`p[axis] <= max`), -1 for the `-axis` face (`-p[axis] <= -min`).
    pub sign: f64,
    /// `B_l` of the paper's `A_l p <= B_l`.
    pub offset: f64,
}

impl HalfSpace {
    /// `A_l p`.
    pub fn lhs(&self, p: &Vec3) -> f64 {
        self.sign * p[self.axis]
    }
    /// The normal as a vector (the row `A_l`).
    pub fn normal(&self) -> Vec3 {
        let mut n = [0.0; 3];
        n[self.axis] = self.sign;
        n
    }
}

impl Aabb {
    /// The `(steps + 1)^3` points of a regular grid over the box, corners included.
    pub fn grid_points(&self, steps: usize) -> impl Iterator<Item = Vec3> + '_ {
        let at = move |f: [usize; 3]| [0, 1, 2].map(|a| self.min[a] + f[a] as f64 / steps as f64 * (self.max[a] - self.min[a]));
        (0..=steps).flat_map(move |i| (0..=steps).flat_map(move |j| (0..=steps).map(move |k| at([i, j, k]))))
    }

    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    pub fn centre(&self) -> Vec3 {
        [0, 1, 2].map(|k| 0.5 * (self.min[k] + self.max[k]))
    }

    pub fn size(&self) -> Vec3 {
        [0, 1, 2].map(|k| self.max[k] - self.min[k])
    }

    /// The box grown by `margin` on every side.
    pub fn inflated(&self, margin: f64) -> Self {
        Self { min: self.min.map(|v| v - margin), max: self.max.map(|v| v + margin) }
    }

    /// The six faces as `A_l p <= B_l`, ordered -x, +x, -y, +y, -z, +z (Sec. IV-C).
    pub fn halfspaces(&self) -> [HalfSpace; 6] {
        let mut faces = [HalfSpace { axis: 0, sign: 1.0, offset: 0.0 }; 6];
        for axis in 0..3 {
            faces[2 * axis] = HalfSpace { axis, sign: -1.0, offset: -self.min[axis] };
            faces[2 * axis + 1] = HalfSpace { axis, sign: 1.0, offset: self.max[axis] };
        }
        faces
    }

    /// Closed containment with a tolerance (positive grows the box).
    pub fn contains(&self, p: &Vec3, tol: f64) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] - tol && p[k] <= self.max[k] + tol)
    }

    /// Interior containment (strict, shrunk by `tol`).
    pub fn contains_strictly(&self, p: &Vec3, tol: f64) -> bool {
        (0..3).all(|k| p[k] > self.min[k] + tol && p[k] < self.max[k] - tol)
    }

    pub fn intersects(&self, other: &Aabb) -> bool {
        (0..3).all(|k| self.min[k] <= other.max[k] && other.min[k] <= self.max[k])
    }

    /// Overlap with positive volume (touching faces do not count).
    pub fn overlaps_open(&self, other: &Aabb) -> bool {
        (0..3).all(|k| self.min[k] < other.max[k] && other.min[k] < self.max[k])
    }

    pub fn intersection(&self, other: &Aabb) -> Option<Aabb> {
        let min = [0, 1, 2].map(|k| self.min[k].max(other.min[k]));
        let max = [0, 1, 2].map(|k| self.max[k].min(other.max[k]));
        (0..3).all(|k| min[k] <= max[k]).then_some(Aabb { min, max })
    }

    /// Euclidean distance from a point to the box (0 inside).
    pub fn distance_to_point(&self, p: &Vec3) -> f64 {
        let mut s = 0.0;
        for k in 0..3 {
            let d = (self.min[k] - p[k]).max(0.0).max(p[k] - self.max[k]);
            s += d * d;
        }
        s.sqrt()
    }

    /// Signed distance: positive outside (Euclidean), negative inside (depth to the nearest face).
    pub fn signed_distance(&self, p: &Vec3) -> f64 {
        if self.contains(p, 0.0) {
            let depth = (0..3).map(|k| (p[k] - self.min[k]).min(self.max[k] - p[k])).fold(f64::INFINITY, f64::min);
            -depth
        } else {
            self.distance_to_point(p)
        }
    }

    /// Signed distance from the segment `a -> b` to the box: the minimum over the segment.
    ///
    /// The signed distance to a convex set is convex: outside it is the Euclidean distance to
    /// the set, inside it is `-depth`, the largest of the six affine functions
    /// `min_k - p_k` and `p_k - max_k`, and the two agree (zero) on the boundary. Along a
    /// segment it is therefore a convex function of `t`, so golden-section search over
    /// `[0, 1]` finds its minimum without splitting the segment where it crosses the faces.
    pub fn segment_signed_distance(&self, a: &Vec3, b: &Vec3) -> f64 {
        let at = |t: f64| self.signed_distance(&[0, 1, 2].map(|k| a[k] + t * (b[k] - a[k])));
        let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
        let g = 0.618_033_988_75;
        let (mut m1, mut m2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        let (mut f1, mut f2) = (at(m1), at(m2));
        // 0.618^60 < 1e-12: the bracket is far below any clearance the planner resolves. The
        // golden ratio makes the kept inner point the next step's other inner point, so each
        // step evaluates the distance once.
        for _ in 0..60 {
            // On a tie either half keeps a minimiser of a convex function.
            if f1 < f2 {
                hi = m2;
                (m2, f2) = (m1, f1);
                m1 = hi - g * (hi - lo);
                f1 = at(m1);
            } else {
                lo = m1;
                (m1, f1) = (m2, f2);
                m2 = lo + g * (hi - lo);
                f2 = at(m2);
            }
        }
        at(0.0).min(at(1.0)).min(at(0.5 * (lo + hi)))
    }

    /// Whether the straight segment `a -> b` passes through the open box (slab test).
    pub fn segment_intersects(&self, a: &Vec3, b: &Vec3) -> bool {
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        for k in 0..3 {
            let d = b[k] - a[k];
            if d.abs() < 1e-12 {
                if a[k] <= self.min[k] || a[k] >= self.max[k] {
                    return false;
                }
            } else {
                let (mut lo, mut hi) = ((self.min[k] - a[k]) / d, (self.max[k] - a[k]) / d);
                if lo > hi {
                    std::mem::swap(&mut lo, &mut hi);
                }
                t0 = t0.max(lo);
                t1 = t1.min(hi);
                if t0 >= t1 {
                    return false;
                }
            }
        }
        true
    }
}

pub fn sub(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn norm(a: &Vec3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

pub fn dist(a: &Vec3, b: &Vec3) -> f64 {
    norm(&sub(a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halfspaces_describe_the_box() {
        let b = Aabb::new([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]);
        let inside = [2.0, 3.0, 4.0];
        assert!(b.halfspaces().iter().all(|h| h.lhs(&inside) <= h.offset));
        let outside = [5.0, 3.0, 4.0];
        assert_eq!(b.halfspaces().iter().filter(|h| h.lhs(&outside) > h.offset).count(), 1);
    }

    #[test]
    fn segment_distance_sees_the_crossing() {
        let b = Aabb::new([0.0; 3], [10.0; 3]);
        // Both ends outside, the segment passes through the middle.
        let d = b.segment_signed_distance(&[-5.0, 5.0, 5.0], &[15.0, 5.0, 5.0]);
        assert!((d + 5.0).abs() < 1e-6, "{d}");
        assert!(b.segment_intersects(&[-5.0, 5.0, 5.0], &[15.0, 5.0, 5.0]));
        let d = b.segment_signed_distance(&[-5.0, 12.0, 5.0], &[15.0, 12.0, 5.0]);
        assert!((d - 2.0).abs() < 1e-6, "{d}");
        assert!(!b.segment_intersects(&[-5.0, 12.0, 5.0], &[15.0, 12.0, 5.0]));
    }
}
