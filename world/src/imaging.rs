//! The camera's record of which face points it has imaged, kept sample by sample.
//!
//! One rule for both users: [`crate::coverage::camera_coverage`] feeds it the flown path (the
//! summary's `coverage`), and the mission feeds it the measured path to credit `V(n)` when a cell
//! is really imaged ([`Imaging::cell_imaged`]). So a mission that says every cell is imaged and
//! the summary's camera coverage cannot disagree on the same path.

use crate::coverage::{blockers_of, first_blocker, imageable, resolution_band, sample_path, CoverageSettings, FaceGrid, PointState};
use crate::model::camera::footprint_side;
use crate::model::cuboids::lateral_axes;
use crate::model::geometry::{Aabb, Vec3};
use crate::scenario::{Face, Scenario};

/// A face point's first-imaged sample when it was never imaged.
pub const NEVER: u32 = u32::MAX;

/// The searched faces of a scenario (or map) and what the camera has imaged of them.
#[derive(Clone, Debug)]
pub struct Imaging {
    scenario: Scenario,
    settings: CoverageSettings,
    pub grids: Vec<FaceGrid>,
    bands: Vec<[f64; 2]>,
    blockers: Vec<Vec<usize>>,
    boxes: Vec<Aabb>,
    /// Per grid, per point: the index of the camera sample that first imaged it ([`NEVER`]).
    first: Vec<Vec<u32>>,
    /// Per grid, per point: `imageable` known (0 unknown, 1 imageable, 2 occluded).
    reach: Vec<Vec<u8>>,
    /// Camera samples taken so far.
    samples: u32,
}

impl Imaging {
    pub fn new(scn: &Scenario, settings: &CoverageSettings) -> Self {
        let mut grids = Vec::new();
        for (oi, obj) in scn.objects.iter().enumerate() {
            for &face in &obj.faces {
                grids.push(FaceGrid::new(oi, face, &obj.bounds, settings.grid_m));
            }
        }
        let w = scn.search.cuboid_depth;
        let bands: Vec<[f64; 2]> = grids.iter().map(|g| resolution_band(scn.objects[g.object].distance, w)).collect();
        let blockers = grids.iter().zip(&bands).map(|(g, b)| blockers_of(scn, g, *b)).collect();
        let first = grids.iter().map(|g| vec![NEVER; g.states.len()]).collect();
        let reach = grids.iter().map(|g| vec![0; g.states.len()]).collect();
        Self { scenario: scn.clone(), settings: *settings, grids, bands, blockers, boxes: scn.keep_out_boxes(), first, reach, samples: 0 }
    }

    pub fn samples(&self) -> usize {
        self.samples as usize
    }

    /// Per grid, per point: the sample that first imaged it ([`NEVER`]).
    pub fn first_imaged(&self) -> &[Vec<u32>] {
        &self.first
    }

    /// Takes over what `old` imaged on the faces both know (same face rectangle), e.g. when the
    /// map grows. Points keep their state; sample stamps restart at this record's count.
    pub fn inherit(&mut self, old: &Imaging) {
        for (g, first) in self.grids.iter_mut().zip(self.first.iter_mut()) {
            let Some(n) = old.grids.iter().position(|o| o.face == g.face && o.rect == g.rect && o.n == g.n) else { continue };
            for (idx, s) in old.grids[n].states.iter().enumerate() {
                if *s == PointState::Imaged {
                    g.states[idx] = PointState::Imaged;
                    first[idx] = first[idx].min(old.first[n][idx]);
                }
            }
        }
        self.samples = self.samples.max(old.samples);
    }

    /// One camera sample at `p`. The gimbal points along the inward normal of the face whose zone
    /// holds `p` (in front of it, at a distance `delta` in its resolution band, laterally within
    /// the face grown by `r(delta)/2`; of several, the face whose `d` is nearest to `delta`); the
    /// face points in the footprint, the square of side `r(delta)` (camera_model) centred on the
    /// projection, with a clear segment to the camera are imaged.
    ///
    /// `margin_m` is the estimate's error bound for a measured `p` (0 on the ground truth): the
    /// band is shrunk by it at both ends, and the footprint is the one of `delta - margin_m`
    /// shrunk by `margin_m` per side, so a point counts only if it is imaged from every position
    /// within `margin_m` of `p` (line of sight is tested from `p`).
    pub fn image(&mut self, p: &Vec3, margin_m: f64) {
        let stamp = self.samples;
        self.samples = self.samples.saturating_add(1);
        let fov = self.scenario.camera.fov_deg;
        let m = margin_m.max(0.0);
        let mut best: Option<(usize, f64, f64)> = None;
        for (n, g) in self.grids.iter().enumerate() {
            let delta = g.depth_of(p);
            if delta < self.bands[n][0] + m || delta > self.bands[n][1] - m {
                continue;
            }
            let half = 0.5 * footprint_side(delta, fov); // (camera_model)
            let (i, j) = lateral_axes(g.face.axis());
            let inside = [i, j].iter().all(|&a| p[a] >= g.rect.min[a] - half && p[a] <= g.rect.max[a] + half);
            let miss = (delta - self.scenario.objects[g.object].distance).abs();
            if inside && best.is_none_or(|(_, _, b)| miss < b) {
                best = Some((n, delta, miss));
            }
        }
        let Some((n, delta, _)) = best else { return };
        let g = &mut self.grids[n];
        let half = 0.5 * footprint_side(delta - m, fov) - m; // (camera_model)
        if half <= 0.0 {
            return;
        }
        let (i, j) = lateral_axes(g.face.axis());
        let (ra, rb) = (g.index_range(0, p[i] - half, p[i] + half), g.index_range(1, p[j] - half, p[j] + half));
        for a in ra {
            for b in rb.clone() {
                let idx = a * g.n[1] + b;
                if g.states[idx] == PointState::Imaged {
                    continue;
                }
                let q = g.point(a, b);
                if first_blocker(p, &q, &self.boxes, &self.blockers[n]).is_none() {
                    g.states[idx] = PointState::Imaged;
                    self.first[n][idx] = stamp;
                }
            }
        }
    }

    /// The straight segment `from -> to` of one step of `dt` (the motion of (agent_dynamics)
    /// within a step), sampled at the settings' rate, both ends included.
    pub fn image_segment(&mut self, from: &Vec3, to: &Vec3, dt: f64, margin_m: f64) {
        for p in sample_path(from, std::slice::from_ref(to), dt, self.settings.sample_hz) {
            self.image(&p, margin_m);
        }
    }

    /// Whether point `idx` of grid `n` is imageable from some admissible position (cached).
    fn point_imageable(&mut self, n: usize, idx: usize) -> bool {
        if self.reach[n][idx] == 0 {
            let g = &self.grids[n];
            let q = g.point(idx / g.n[1], idx % g.n[1]);
            let ok = imageable(&self.scenario, g, &q, &self.blockers[n], &self.settings).is_ok();
            self.reach[n][idx] = if ok { 1 } else { 2 };
        }
        self.reach[n][idx] == 1
    }

    /// Whether every imageable face point of `cell` (a flat rectangle on a searched face of the
    /// given normal) has been imaged. Points no admissible position can image (occluded) do not
    /// count against it; a cell on no searched face is never imaged.
    pub fn cell_imaged(&mut self, face: Face, cell: &Aabb) -> bool {
        let Some((n, ra, rb)) = cell_points(&self.grids, face, cell) else { return false };
        for a in ra {
            for b in rb.clone() {
                let idx = a * self.grids[n].n[1] + b;
                if self.grids[n].states[idx] != PointState::Imaged && self.point_imageable(n, idx) {
                    return false;
                }
            }
        }
        true
    }
}

/// The grid holding `cell` and the ranges of its points whose centres lie in the cell.
fn cell_points(grids: &[FaceGrid], face: Face, cell: &Aabb) -> Option<(usize, std::ops::Range<usize>, std::ops::Range<usize>)> {
    let k = face.axis();
    let n =
        grids.iter().position(|g| g.face == face && (g.rect.min[k] - cell.min[k]).abs() < 1e-6 && g.rect.contains(&cell.centre(), 1e-6))?;
    let (i, j) = lateral_axes(k);
    let g = &grids[n];
    let (ra, rb) = (g.index_range(0, cell.min[i] - 1e-9, cell.max[i] + 1e-9), g.index_range(1, cell.min[j] - 1e-9, cell.max[j] + 1e-9));
    (!ra.is_empty() && !rb.is_empty()).then_some((n, ra, rb))
}

/// On finished grids (camera coverage's, occlusion decided): every point of `cell` is imaged or
/// occluded. The same verdict as [`Imaging::cell_imaged`] on the same path.
pub fn cell_done(grids: &[FaceGrid], face: Face, cell: &Aabb) -> bool {
    let Some((n, ra, rb)) = cell_points(grids, face, cell) else { return false };
    let g = &grids[n];
    ra.flat_map(|a| rb.clone().map(move |b| a * g.n[1] + b)).all(|idx| g.states[idx] != PointState::NotImaged)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 60 m cube at the origin searched on +x from `d` with `r(d) = 31.18 m` (d = 27, FoV 60 deg).
    fn cube(obstacles: &str) -> Scenario {
        let text = format!(
            "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [200.0, 200.0, 10.0]\n\
             [camera]\nfov_deg = 60.0\n[search]\nhorizon = 5\nweights = [0.3, 0.001, 1.5]\nmax_steps = 10\n\
             [[object]]\nmin = [0.0, 0.0, 0.0]\nmax = [60.0, 60.0, 60.0]\ndistance = 27.0\nfaces = [\"+x\"]\n{obstacles}"
        );
        Scenario::parse(&text, std::path::Path::new("t.toml")).expect("scenario")
    }

    /// The lower-left 30 m cell of the +x face: y, z in [0, 30].
    fn cell(y0: f64, z0: f64) -> Aabb {
        Aabb::new([60.0, y0, z0], [60.0, y0 + 30.0, z0 + 30.0])
    }

    #[test]
    fn a_sweep_credits_a_cell_only_when_its_footprints_covered_all_of_it() {
        let s = CoverageSettings::default();
        // At d = 27 the footprint is 31.18 m: a sweep along y at z = 15 covers z in [-0.59, 30.59],
        // so it images both lower cells once it has passed y = 15 +- 0.59 and y = 45 +- 0.59.
        let mut im = Imaging::new(&cube(""), &s);
        im.image_segment(&[87.0, -5.0, 15.0], &[87.0, 14.0, 15.0], 1.0, 0.0);
        // Up to y = 14 the footprint reached y = 29.59 < 30: the first cell is not whole yet.
        assert!(!im.cell_imaged(Face::PlusX, &cell(0.0, 0.0)));
        im.image_segment(&[87.0, 14.0, 15.0], &[87.0, 46.0, 15.0], 1.0, 0.0);
        assert!(im.cell_imaged(Face::PlusX, &cell(0.0, 0.0)));
        assert!(im.cell_imaged(Face::PlusX, &cell(30.0, 0.0)));
        assert!(!im.cell_imaged(Face::PlusX, &cell(0.0, 30.0)), "the upper row was never in a footprint");
        // The same sweep 1 m too low (z = 14: footprint z in [-1.59, 29.59]) misses the cell's top strip.
        let mut low = Imaging::new(&cube(""), &s);
        low.image_segment(&[87.0, -5.0, 14.0], &[87.0, 60.0, 14.0], 1.0, 0.0);
        assert!(!low.cell_imaged(Face::PlusX, &cell(0.0, 0.0)));
        // ... and a margin for the estimate's error removes what the exact sweep just covered.
        let mut margin = Imaging::new(&cube(""), &s);
        margin.image_segment(&[87.0, -5.0, 15.0], &[87.0, 60.0, 15.0], 1.0, 1.0);
        assert!(!margin.cell_imaged(Face::PlusX, &cell(0.0, 0.0)));
    }

    #[test]
    fn a_cell_behind_an_obstacle_is_not_credited() {
        // A slab half-way between the camera's zone and the lower-left cell (x in [72, 73], y in
        // [10, 20]) shadows part of it from a straight-on sweep; cameras aside could see behind it,
        // so the shadow is imageable, not occluded, and the cell stays uncredited.
        let slab = "[[obstacle]]\nmin = [72.0, 10.0, 0.0]\nmax = [73.0, 20.0, 100.0]\n";
        let s = CoverageSettings::default();
        let mut im = Imaging::new(&cube(slab), &s);
        im.image_segment(&[87.0, 15.0, 15.0], &[87.0, 15.5, 15.0], 1.0, 0.0);
        assert!(!im.cell_imaged(Face::PlusX, &cell(0.0, 0.0)));
        let mut free = Imaging::new(&cube(""), &s);
        free.image_segment(&[87.0, 15.0, 15.0], &[87.0, 15.5, 15.0], 1.0, 0.0);
        assert!(free.cell_imaged(Face::PlusX, &cell(0.0, 0.0)));
    }

    #[test]
    fn the_record_agrees_with_camera_coverage_and_a_grown_map_keeps_it() {
        let s = CoverageSettings::default();
        let path = sample_path(&[87.0, -5.0, 15.0], &[[87.0, 60.0, 15.0], [87.0, 60.0, 45.0], [87.0, -5.0, 45.0]], 1.0, 10.0);
        let mut im = Imaging::new(&cube(""), &s);
        path.iter().for_each(|p| im.image(p, 0.0));
        let cov = crate::coverage::camera_coverage(&cube(""), &path, &s);
        assert_eq!(im.grids[0].states, cov.grids[0].states);
        assert_eq!(cov.fraction, 1.0);
        // A new map (here with an obstacle far away) takes over every imaged point.
        let mut grown = Imaging::new(&cube("[[obstacle]]\nmin = [500.0, 0.0, 0.0]\nmax = [510.0, 10.0, 10.0]\n"), &s);
        grown.inherit(&im);
        assert!([(0.0, 0.0), (30.0, 0.0), (0.0, 30.0), (30.0, 30.0)].iter().all(|(y, z)| grown.cell_imaged(Face::PlusX, &cell(*y, *z))));
    }
}
