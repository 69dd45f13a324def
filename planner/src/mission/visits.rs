//! `V(n)` (Sec. VI-B): which search cuboids of the current map the vehicle has passed through.
//! The mission owns the one record; the MPC is handed it each tick.

use world::model::cuboids::SearchCuboid;
use world::model::geometry::{Aabb, Vec3};

#[derive(Clone, Debug, Default)]
pub struct Visits {
    cuboids: Vec<SearchCuboid>,
    visited: Vec<bool>,
}

impl Visits {
    /// The cuboids of a new map: a cuboid that was visited on the old map (the same box) or is
    /// `preset` (its face is marked searched on the map) starts visited.
    pub fn replace(&mut self, cuboids: Vec<SearchCuboid>, preset: &[bool]) {
        let visited =
            cuboids.iter().enumerate().map(|(i, c)| preset.get(i).copied().unwrap_or(false) || self.was_visited(&c.bounds)).collect();
        self.cuboids = cuboids;
        self.visited = visited;
    }

    /// Takes over the flags of `boxes` (a checkpoint's), matched box by box.
    pub(crate) fn restore(&mut self, boxes: &[(Aabb, bool)]) {
        for (c, v) in self.cuboids.iter().zip(self.visited.iter_mut()) {
            *v |= boxes.iter().any(|(b, bv)| *bv && *b == c.bounds);
        }
    }

    fn was_visited(&self, b: &Aabb) -> bool {
        self.cuboids.iter().zip(&self.visited).any(|(c, v)| *v && c.bounds == *b)
    }

    /// `V(n) = 1` for every cuboid containing the estimated position `p` with `margin_m` to spare on
    /// every side (the estimate's error, `mission::estimate`; 0 with an exact state); returns how
    /// many were new. A cuboid thinner than `2 margin_m` is not credited from this sample.
    pub(crate) fn observe(&mut self, p: &Vec3, margin_m: f64) -> usize {
        let mut new = 0;
        for (c, v) in self.cuboids.iter().zip(self.visited.iter_mut()) {
            if !*v && c.bounds.contains(p, 1e-9 - margin_m) {
                *v = true;
                new += 1;
            }
        }
        new
    }

    /// `V(n) = 1` for every cuboid whose cell `camera` has imaged ([`super::credit::Credit::Footprint`]);
    /// returns how many were new.
    pub(crate) fn observe_camera(&mut self, camera: &mut super::credit::CameraCredit) -> usize {
        let mut new = 0;
        for (c, v) in self.cuboids.iter().zip(self.visited.iter_mut()) {
            if !*v && camera.credits(c) {
                *v = true;
                new += 1;
            }
        }
        new
    }

    pub fn flags(&self) -> &[bool] {
        &self.visited
    }

    pub fn cuboids(&self) -> &[SearchCuboid] {
        &self.cuboids
    }

    pub fn count(&self) -> usize {
        self.visited.iter().filter(|v| **v).count()
    }

    pub fn len(&self) -> usize {
        self.cuboids.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cuboids.is_empty()
    }

    pub fn all_visited(&self) -> bool {
        self.visited.iter().all(|v| *v)
    }

    /// Forgets every visit (`--loop-mission`).
    pub fn clear(&mut self) {
        self.visited.iter_mut().for_each(|v| *v = false);
    }
}
