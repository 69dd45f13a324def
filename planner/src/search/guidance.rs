//! Choice of the distance target `x*` of (mission_objective).
//!
//! The paper takes `x*` as the centroid of the nearest unvisited cuboid, nearest by straight-line
//! distance. Behind an obstacle that target pulls the UAV into the wall and the MPC stalls there.
//! We measure "nearest" along collision-free paths (a grid distance field per cuboid, built once
//! per map) and, when the centroid is not in line of sight, use the farthest visible point of the
//! shortest path instead (a carrot). With a clear line of sight this is exactly the paper's `x*`.

use std::collections::BinaryHeap;

use world::model::geometry::{Aabb, Vec3};

/// Grid distance fields towards each cuboid centroid.
#[derive(Clone, Debug)]
pub struct Guidance {
    origin: Vec3,
    cell: f64,
    dims: [usize; 3],
    free: Vec<bool>,
    /// Per cuboid: geodesic distance [m] of every cell to its centroid (INFINITY if cut off).
    fields: Vec<Vec<f32>>,
    targets: Vec<Vec3>,
    keep_out: Vec<Aabb>,
}

impl Guidance {
    /// `keep_out` boxes already grown by the safety margin; `area` finite box of the grid.
    pub fn new(area: Aabb, keep_out: &[Aabb], targets: &[Vec3], cell: f64) -> Self {
        let dims = [0, 1, 2].map(|k| (((area.max[k] - area.min[k]) / cell).ceil() as usize).max(1));
        let n = dims[0] * dims[1] * dims[2];
        let mut g = Guidance {
            origin: area.min,
            cell,
            dims,
            free: vec![true; n],
            fields: Vec::new(),
            targets: targets.to_vec(),
            keep_out: keep_out.to_vec(),
        };
        // A cell is blocked when its centre is within half a cell diagonal of a grown box.
        let pad = 0.5 * cell * 3f64.sqrt();
        for idx in 0..n {
            let c = g.centre(idx);
            g.free[idx] = !keep_out.iter().any(|b| b.inflated(pad).contains(&c, 0.0));
        }
        g.fields = targets.iter().map(|t| g.distance_field(t)).collect();
        g
    }

    fn index(&self, i: [usize; 3]) -> usize {
        (i[2] * self.dims[1] + i[1]) * self.dims[0] + i[0]
    }

    fn coords(&self, idx: usize) -> [usize; 3] {
        let x = idx % self.dims[0];
        let y = (idx / self.dims[0]) % self.dims[1];
        let z = idx / (self.dims[0] * self.dims[1]);
        [x, y, z]
    }

    fn centre(&self, idx: usize) -> Vec3 {
        let c = self.coords(idx);
        [0, 1, 2].map(|k| self.origin[k] + (c[k] as f64 + 0.5) * self.cell)
    }

    fn cell_of(&self, p: &Vec3) -> usize {
        let c = [0, 1, 2].map(|k| (((p[k] - self.origin[k]) / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1));
        self.index(c)
    }

    /// The free cell nearest to `p` (its own cell when free).
    fn free_cell_near(&self, p: &Vec3) -> Option<usize> {
        let own = self.cell_of(p);
        if self.free[own] {
            return Some(own);
        }
        let c = self.coords(own);
        for radius in 1..6isize {
            let mut best: Option<(f64, usize)> = None;
            for dz in -radius..=radius {
                for dy in -radius..=radius {
                    for dx in -radius..=radius {
                        let q = [c[0] as isize + dx, c[1] as isize + dy, c[2] as isize + dz];
                        if (0..3).any(|k| q[k] < 0 || q[k] >= self.dims[k] as isize) {
                            continue;
                        }
                        let idx = self.index(q.map(|v| v as usize));
                        if self.free[idx] {
                            let d = world::model::geometry::dist(&self.centre(idx), p);
                            if best.is_none_or(|(bd, _)| d < bd) {
                                best = Some((d, idx));
                            }
                        }
                    }
                }
            }
            if let Some((_, idx)) = best {
                return Some(idx);
            }
        }
        None
    }

    fn neighbours(&self, idx: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let c = self.coords(idx);
        (0..27).filter(|&k| k != 13).filter_map(move |k| {
            let d = [k % 3, (k / 3) % 3, k / 9].map(|v| v as isize - 1);
            let q = [0, 1, 2].map(|a| c[a] as isize + d[a]);
            if (0..3).any(|a| q[a] < 0 || q[a] >= self.dims[a] as isize) {
                return None;
            }
            let len = ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) as f64).sqrt() * self.cell;
            Some((self.index(q.map(|v| v as usize)), len))
        })
    }

    fn distance_field(&self, target: &Vec3) -> Vec<f32> {
        let mut dist = vec![f32::INFINITY; self.free.len()];
        let Some(start) = self.free_cell_near(target) else { return dist };
        #[derive(PartialEq)]
        struct Item(f32, usize);
        impl Eq for Item {}
        impl Ord for Item {
            fn cmp(&self, o: &Self) -> std::cmp::Ordering {
                o.0.total_cmp(&self.0)
            }
        }
        impl PartialOrd for Item {
            fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(o))
            }
        }
        let mut heap = BinaryHeap::new();
        let d0 = world::model::geometry::dist(&self.centre(start), target) as f32;
        dist[start] = d0;
        heap.push(Item(d0, start));
        while let Some(Item(d, idx)) = heap.pop() {
            if d > dist[idx] {
                continue;
            }
            for (nb, len) in self.neighbours(idx) {
                if !self.free[nb] {
                    continue;
                }
                let nd = d + len as f32;
                if nd < dist[nb] {
                    dist[nb] = nd;
                    heap.push(Item(nd, nb));
                }
            }
        }
        dist
    }

    /// Collision-free path length from `p` to target `n` (INFINITY when cut off).
    pub fn path_length(&self, n: usize, p: &Vec3) -> f64 {
        if self.line_of_sight(p, &self.targets[n]) {
            return world::model::geometry::dist(p, &self.targets[n]);
        }
        match self.free_cell_near(p) {
            Some(idx) => self.fields[n][idx] as f64 + world::model::geometry::dist(&self.centre(idx), p),
            None => f64::INFINITY,
        }
    }

    pub fn line_of_sight(&self, a: &Vec3, b: &Vec3) -> bool {
        !self.keep_out.iter().any(|o| o.segment_intersects(a, b))
    }

    /// The distance target for cuboid `n` seen from `p`: its centroid when visible, else the
    /// farthest visible point of the shortest grid path towards it.
    pub fn target_point(&self, n: usize, p: &Vec3) -> Vec3 {
        let goal = self.targets[n];
        if self.line_of_sight(p, &goal) {
            return goal;
        }
        let Some(mut idx) = self.free_cell_near(p) else { return goal };
        let field = &self.fields[n];
        let mut carrot = self.centre(idx);
        for _ in 0..10_000 {
            let next = self.neighbours(idx).filter(|(nb, _)| self.free[*nb]).min_by(|a, b| field[a.0].total_cmp(&field[b.0]));
            match next {
                Some((nb, _)) if field[nb] < field[idx] => idx = nb,
                _ => break,
            }
            let c = self.centre(idx);
            if self.line_of_sight(p, &c) {
                carrot = c;
            } else {
                break;
            }
        }
        carrot
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn carrot_goes_around_a_wall() {
        let wall = Aabb::new([45.0, -100.0, 0.0], [55.0, 100.0, 60.0]);
        let g = Guidance::new(Aabb::new([0.0, -150.0, 0.0], [100.0, 150.0, 100.0]), &[wall], &[[90.0, 0.0, 10.0]], 5.0);
        let p = [10.0, 0.0, 10.0];
        let c = g.target_point(0, &p);
        assert!(g.line_of_sight(&p, &c));
        assert!(c != [90.0, 0.0, 10.0]);
        // The path goes over the wall (60 m) or around it (100 m): longer than straight.
        assert!(g.path_length(0, &p) > 80.0 + 20.0);
        let open = [90.0, 50.0, 80.0];
        assert_eq!(g.target_point(0, &open), [90.0, 0.0, 10.0]);
    }
}
