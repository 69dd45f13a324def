//! Camera coverage as the camera achieved it: the share of each searched face that the
//! gimballed camera imaged from the flown path at the required resolution, with a clear line of
//! sight, and the share that no admissible camera position can image at all (occluded).
//!
//! Solver-free. The method and its choices are in `docs/formulation.md`, "Camera coverage".

use serde::Serialize;

use crate::imaging::{Imaging, NEVER};
use crate::model::camera::footprint_side;
use crate::model::cuboids::{face_rect, lateral_axes};
use crate::model::geometry::{Aabb, Vec3};
use crate::scenario::{Face, Scenario};

/// How finely the faces and the path are sampled.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CoverageSettings {
    /// Largest side of a face grid cell [m]; each cell is one face point, at its centre.
    pub grid_m: f64,
    /// Camera samples per second along the flown path (the straight segment between steps).
    pub sample_hz: f64,
    /// Lateral candidate positions per axis tried before a face point is declared occluded.
    pub candidates_per_axis: usize,
}

impl Default for CoverageSettings {
    fn default() -> Self {
        Self { grid_m: 0.5, sample_hz: 10.0, candidates_per_axis: 7 }
    }
}

/// What became of one face point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PointState {
    NotImaged,
    Imaged,
    /// No admissible camera position images it (and the flown path did not either).
    Occluded,
}

/// One searched face rasterised into points.
#[derive(Clone, Debug, Serialize)]
pub struct FaceGrid {
    pub object: usize,
    pub face: Face,
    /// The face rectangle (flat along the normal).
    pub rect: Aabb,
    /// Points along the first and the second lateral axis of [`lateral_axes`].
    pub n: [usize; 2],
    /// Per point, index `a * n[1] + b` for point `(a, b)`.
    pub states: Vec<PointState>,
}

impl FaceGrid {
    /// The face `face` of `bounds` (or a flat cell of it) rasterised at `grid_m` or finer.
    pub fn new(object: usize, face: Face, bounds: &Aabb, grid_m: f64) -> Self {
        let rect = face_rect(bounds, face);
        let (i, j) = lateral_axes(face.axis());
        let count = |len: f64| ((len / grid_m) - 1e-9).ceil().max(1.0) as usize;
        let n = [count(rect.max[i] - rect.min[i]), count(rect.max[j] - rect.min[j])];
        Self { object, face, rect, n, states: vec![PointState::NotImaged; n[0] * n[1]] }
    }

    /// Cell sides along the two lateral axes [m].
    pub fn cell(&self) -> [f64; 2] {
        let (i, j) = lateral_axes(self.face.axis());
        [(self.rect.max[i] - self.rect.min[i]) / self.n[0] as f64, (self.rect.max[j] - self.rect.min[j]) / self.n[1] as f64]
    }

    /// The face point `(a, b)`: the centre of its cell, on the face plane.
    pub fn point(&self, a: usize, b: usize) -> Vec3 {
        let (i, j) = lateral_axes(self.face.axis());
        let c = self.cell();
        let mut p = self.rect.min;
        p[i] += (a as f64 + 0.5) * c[0];
        p[j] += (b as f64 + 0.5) * c[1];
        p
    }

    fn plane(&self) -> f64 {
        self.rect.min[self.face.axis()]
    }

    /// Camera distance from the face plane, positive in front of the face.
    pub fn depth_of(&self, p: &Vec3) -> f64 {
        self.face.sign() * (p[self.face.axis()] - self.plane())
    }

    /// Point indices along one lateral axis whose centres lie in `[lo, hi]`.
    pub(crate) fn index_range(&self, axis: usize, lo: f64, hi: f64) -> std::ops::Range<usize> {
        let (i, j) = lateral_axes(self.face.axis());
        let (min, c, n) =
            if axis == 0 { (self.rect.min[i], self.cell()[0], self.n[0]) } else { (self.rect.min[j], self.cell()[1], self.n[1]) };
        let first = ((lo - min) / c - 0.5).ceil().max(0.0) as usize;
        let last = ((hi - min) / c - 0.5).floor();
        if last < 0.0 {
            return 0..0;
        }
        first..(last as usize + 1).min(n)
    }

    fn count(&self, state: PointState) -> usize {
        self.states.iter().filter(|s| **s == state).count()
    }

    pub fn area_m2(&self) -> f64 {
        let c = self.cell();
        c[0] * c[1] * self.states.len() as f64
    }
}

/// The resolution band of camera distances around `d`: `[max(d - w, d/2), d + w]`, `w` the
/// scenario's `search.cuboid_depth`, so that the cuboids of both sizing modes lie inside it.
pub fn resolution_band(d: f64, w: f64) -> [f64; 2] {
    [(d - w).max(0.5 * d), d + w]
}

/// Per face: the scenario's boxes that can stand between a camera in the face's zone and the face
/// (obstacles and the other objects), as indices into [`Scenario::keep_out_boxes`].
pub fn blockers_of(scn: &Scenario, grid: &FaceGrid, band: [f64; 2]) -> Vec<usize> {
    let k = grid.face.axis();
    let (i, j) = lateral_axes(k);
    let reach = 0.5 * footprint_side(band[1], scn.camera.fov_deg);
    // Every camera->point segment lies in this box: the face grown by the far footprint, out to the far band.
    let mut hull = grid.rect;
    for a in [i, j] {
        hull.min[a] -= reach;
        hull.max[a] += reach;
    }
    let far = grid.plane() + grid.face.sign() * band[1];
    hull.min[k] = hull.min[k].min(far);
    hull.max[k] = hull.max[k].max(far);
    let own = scn.obstacles.len() + grid.object;
    scn.keep_out_boxes().iter().enumerate().filter(|(n, b)| *n != own && b.overlaps_open(&hull)).map(|(n, _)| n).collect()
}

/// The box of `boxes` (its index) that, grown by `margin`, holds `p` strictly inside: a position
/// the UAV is never at.
pub fn grown_box_holding(boxes: &[Aabb], margin: f64, p: &Vec3) -> Option<usize> {
    boxes.iter().position(|b| b.inflated(margin).contains_strictly(p, 0.0))
}

/// The first box (index into `boxes`, among `which`) the segment `from -> to` passes through.
pub fn first_blocker(from: &Vec3, to: &Vec3, boxes: &[Aabb], which: &[usize]) -> Option<usize> {
    which.iter().copied().find(|n| boxes[*n].segment_intersects(from, to))
}

/// Why a face point cannot be imaged from any admissible position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hider {
    /// A keep-out box (index into [`Scenario::keep_out_boxes`]) blocks the view or the position.
    Box(usize),
    /// Every candidate position lies outside the surveillance area (or below the ground).
    Bounds,
}

/// Whether some admissible camera position images face point `q` of `grid`: a position at a
/// distance in the band, with `q` inside its footprint, inside the surveillance area, outside every
/// keep-out box grown by the safety margin, with a clear segment to `q`. Candidates are the band's
/// ends and middle times a `candidates_per_axis`-square lattice over the footprint, straight-on
/// first. `Err` names what hides the straight-on view (or the first candidate's blocker).
pub fn imageable(scn: &Scenario, grid: &FaceGrid, q: &Vec3, blockers: &[usize], settings: &CoverageSettings) -> Result<(), Hider> {
    let obj = &scn.objects[grid.object];
    let band = resolution_band(obj.distance, scn.search.cuboid_depth);
    let boxes = scn.keep_out_boxes();
    let margin = scn.agent.safety_margin;
    let k = grid.face.axis();
    let (i, j) = lateral_axes(k);
    let m = settings.candidates_per_axis.max(1);
    let mut offsets: Vec<f64> = (0..m).map(|s| if m == 1 { 0.0 } else { -1.0 + 2.0 * s as f64 / (m - 1) as f64 }).collect();
    offsets.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let mut first_hider = None;
    for depth in [obj.distance.clamp(band[0], band[1]), band[0], band[1]] {
        // A hair inside the footprint's edge, so the candidate still contains `q`.
        let half = 0.5 * footprint_side(depth, scn.camera.fov_deg) * (1.0 - 1e-9);
        for u in &offsets {
            for v in &offsets {
                let mut p = *q;
                p[k] += grid.face.sign() * depth;
                p[i] += u * half;
                p[j] += v * half;
                let hider = if !scn.bounds.contains(&p, 0.0) {
                    Some(Hider::Bounds)
                } else if let Some(n) = grown_box_holding(&boxes, margin, &p) {
                    Some(Hider::Box(n))
                } else {
                    first_blocker(&p, q, &boxes, blockers).map(Hider::Box)
                };
                match hider {
                    None => return Ok(()),
                    Some(h) => {
                        first_hider.get_or_insert(h);
                    }
                }
            }
        }
    }
    Err(first_hider.unwrap_or(Hider::Bounds))
}

/// Coverage of one face.
#[derive(Clone, Debug, Serialize)]
pub struct FaceCoverage {
    pub object: usize,
    pub face: &'static str,
    pub area_m2: f64,
    pub imaged_m2: f64,
    /// Area no admissible position can image.
    pub occluded_m2: f64,
    /// `imaged / area`.
    pub fraction: f64,
    /// `imaged / (area - occluded)` (1 when nothing is imageable).
    pub imageable_fraction: f64,
    /// The boxes that hide the occluded area, with the area each hides [m^2].
    pub hidden_by: Vec<(String, f64)>,
}

/// Coverage of all searched faces by the camera along a path.
#[derive(Clone, Debug, Serialize)]
pub struct CameraCoverage {
    /// Imaged share of all searched face area.
    pub fraction: f64,
    /// Imaged share of the imageable face area (all area less the occluded).
    pub imageable_fraction: f64,
    /// Occluded share of all searched face area.
    pub occluded_fraction: f64,
    pub settings: CoverageSettings,
    /// Camera samples taken along the path.
    pub samples: usize,
    /// Index of the sample after which every imageable point was imaged (`None`: some never was).
    pub full_at_sample: Option<usize>,
    pub per_face: Vec<FaceCoverage>,
    /// The rasterised faces, for the face-coverage picture.
    #[serde(skip)]
    pub grids: Vec<FaceGrid>,
}

/// The path sampled at `hz` or finer: the straight segment between consecutive positions, which is
/// the motion of (agent_dynamics) within a step (`p' = p + dT v`, the velocity held over the step).
pub fn sample_path(start: &Vec3, positions: &[Vec3], dt: f64, hz: f64) -> Vec<Vec3> {
    let per_step = ((dt * hz) - 1e-9).ceil().max(1.0) as usize;
    let mut out = Vec::with_capacity(positions.len() * per_step + 1);
    let mut prev = *start;
    for p in positions {
        for s in 0..per_step {
            let f = s as f64 / per_step as f64;
            out.push([0, 1, 2].map(|k| prev[k] + f * (p[k] - prev[k])));
        }
        prev = *p;
    }
    out.push(prev);
    out
}

/// The box label used in reports: kind, index and corners.
pub fn keep_out_label(scn: &Scenario, n: usize) -> String {
    let (kind, b) = if n < scn.obstacles.len() {
        (format!("obstacle[{n}]"), scn.obstacles[n])
    } else {
        (format!("object[{}]", n - scn.obstacles.len()), scn.objects[n - scn.obstacles.len()].bounds)
    };
    format!("{kind} [{:.1}, {:.1}, {:.1}]-[{:.1}, {:.1}, {:.1}]", b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2])
}

/// What [`Hider`] names, as reports print it.
pub fn hider_label(scn: &Scenario, h: Hider) -> String {
    match h {
        Hider::Box(n) => keep_out_label(scn, n),
        Hider::Bounds => "the surveillance area".to_string(),
    }
}

/// The camera coverage of `samples` (camera positions) on the scenario's searched faces.
///
/// At each sample the gimbal points along the inward normal of the face whose zone holds the
/// camera: in front of the face, at a distance `delta` in [`resolution_band`], laterally within the
/// face grown by `r(delta)/2`. Where zones overlap, the face whose `d` is nearest to `delta`. The
/// footprint is the square of side `r(delta)` (camera_model) centred on the camera's projection; a
/// face point in it is imaged when the segment to it crosses no obstacle and no other object.
pub fn camera_coverage(scn: &Scenario, samples: &[Vec3], settings: &CoverageSettings) -> CameraCoverage {
    let mut imaging = Imaging::new(scn, settings);
    for p in samples {
        imaging.image(p, 0.0);
    }
    let first = imaging.first_imaged().to_vec();
    let mut grids = imaging.grids;
    let blockers: Vec<Vec<usize>> =
        grids.iter().map(|g| blockers_of(scn, g, resolution_band(scn.objects[g.object].distance, scn.search.cuboid_depth))).collect();
    let mut per_face = Vec::new();
    let (mut total, mut imaged, mut occluded) = (0.0, 0.0, 0.0);
    for (n, g) in grids.iter_mut().enumerate() {
        let mut hidden: Vec<(Hider, usize)> = Vec::new();
        for a in 0..g.n[0] {
            for b in 0..g.n[1] {
                let idx = a * g.n[1] + b;
                if g.states[idx] == PointState::Imaged {
                    continue;
                }
                if let Err(h) = imageable(scn, g, &g.point(a, b), &blockers[n], settings) {
                    g.states[idx] = PointState::Occluded;
                    match hidden.iter_mut().find(|(x, _)| *x == h) {
                        Some((_, c)) => *c += 1,
                        None => hidden.push((h, 1)),
                    }
                }
            }
        }
        let c = g.cell();
        let cell_area = c[0] * c[1];
        let area = g.area_m2();
        let im = g.count(PointState::Imaged) as f64 * cell_area;
        let oc = g.count(PointState::Occluded) as f64 * cell_area;
        per_face.push(FaceCoverage {
            object: g.object,
            face: g.face.name(),
            area_m2: area,
            imaged_m2: im,
            occluded_m2: oc,
            fraction: im / area,
            imageable_fraction: if area - oc > 0.0 { im / (area - oc) } else { 1.0 },
            hidden_by: hidden.iter().map(|(h, count)| (hider_label(scn, *h), *count as f64 * cell_area)).collect(),
        });
        total += area;
        imaged += im;
        occluded += oc;
    }
    // The sample that imaged the last imageable point (occluded points are never asked for).
    let full_at_sample = grids
        .iter()
        .zip(&first)
        .flat_map(|(g, f)| g.states.iter().zip(f).filter(|(s, _)| **s != PointState::Occluded).map(|(_, f)| *f))
        .try_fold(0u32, |m, f| (f != NEVER).then_some(m.max(f)))
        .map(|m| m as usize);
    CameraCoverage {
        full_at_sample,
        fraction: if total > 0.0 { imaged / total } else { 1.0 },
        imageable_fraction: if total - occluded > 0.0 { imaged / (total - occluded) } else { 1.0 },
        occluded_fraction: if total > 0.0 { occluded / total } else { 0.0 },
        settings: *settings,
        samples: samples.len(),
        per_face,
        grids,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::camera::distance_for_footprint;

    /// A 60 m cube at the origin searched on +x, with `d` such that `r(d) = 30 m` (FoV 60 deg),
    /// band `d +- 2 m`, no bounds, and the given obstacles.
    fn cube_scenario(obstacles: &str) -> Scenario {
        let d = distance_for_footprint(30.0, 60.0);
        let text = format!(
            "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [200.0, 200.0, 10.0]\n\
             [camera]\nfov_deg = 60.0\n[search]\nhorizon = 5\nweights = [0.3, 0.001, 0.001]\nmax_steps = 10\n\
             [[object]]\nmin = [0.0, 0.0, 0.0]\nmax = [60.0, 60.0, 60.0]\ndistance = {d}\nfaces = [\"+x\"]\n{obstacles}"
        );
        Scenario::parse(&text, std::path::Path::new("t.toml")).expect("scenario")
    }

    fn d() -> f64 {
        distance_for_footprint(30.0, 60.0)
    }

    #[test]
    fn a_camera_straight_on_images_a_footprint_and_a_pass_images_half_the_face() {
        let scn = cube_scenario("");
        let s = CoverageSettings::default();
        // One camera at the centre of the lower-left quarter images exactly a quarter.
        let c = camera_coverage(&scn, &[[60.0 + d(), 15.0, 15.0]], &s);
        assert!((c.fraction - 0.25).abs() < 1e-9, "{}", c.fraction);
        // A straight pass along y at z = 15 (its footprint spans z in [0, 30]) images the lower half:
        // 0.5 by hand (the face is 60 m tall, the footprint 30 m).
        let path = sample_path(&[60.0 + d(), -20.0, 15.0], &[[60.0 + d(), 80.0, 15.0]], 10.0, 10.0);
        let c = camera_coverage(&scn, &path, &s);
        assert!((c.fraction - 0.5).abs() < 1e-9, "{}", c.fraction);
        assert_eq!(c.occluded_fraction, 0.0);
        assert!((c.per_face[0].imaged_m2 - 1800.0).abs() < 1e-6);
    }

    #[test]
    fn an_obstacle_between_zone_and_face_removes_exactly_its_shadow() {
        // One camera straight on at the centre of the lower-left quarter, p = (60 + d, 15, 15): its
        // footprint is y, z in [0, 30]. A full-height slab centred on y = 15, half-width h = 2.5 m,
        // whose near side (to the camera) is half-way, t = (x - 60) / d = 1/2. A ray from p to the
        // face point (y, z) is at y + (15 - y) t there, inside the slab iff |y - 15| < h / (1 - t) = 5;
        // nearer the face (smaller t) the band is narrower. So the shadow is y in [10, 20] over the whole
        // footprint height: 300 of the footprint's 900 m^2, by hand.
        let x1 = 60.0 + 0.5 * d();
        let slab = format!("[[obstacle]]\nmin = [{}, 12.5, 0.0]\nmax = [{x1}, 17.5, 100.0]\n", x1 - 1.0);
        let s = CoverageSettings::default();
        let camera = [[60.0 + d(), 15.0, 15.0]];
        let free = camera_coverage(&cube_scenario(""), &camera, &s);
        let shadowed = camera_coverage(&cube_scenario(&slab), &camera, &s);
        assert!((free.per_face[0].imaged_m2 - 900.0).abs() < 1e-6, "{}", free.per_face[0].imaged_m2);
        assert!((shadowed.per_face[0].imaged_m2 - 600.0).abs() < 1e-6, "{}", shadowed.per_face[0].imaged_m2);
        // Exactly the strip behind the slab is missing.
        let g = &shadowed.grids[0];
        for a in 0..g.n[0] {
            for b in 0..g.n[1] {
                let q = g.point(a, b);
                let in_footprint = q[1] < 30.0 && q[2] < 30.0;
                let behind = q[1] > 10.0 && q[1] < 20.0;
                assert_eq!(g.states[a * g.n[1] + b] == PointState::Imaged, in_footprint && !behind, "{q:?}");
            }
        }
        // The slab is far enough from the face for cameras aside to see behind it: nothing is occluded.
        assert_eq!(shadowed.occluded_fraction, 0.0);
    }

    #[test]
    fn a_point_behind_a_wall_that_no_position_can_see_round_is_occluded_and_named() {
        // A wall 1 m in front of the face over y in [20, 40]: its middle (y = 30) needs a lateral view
        // angle beyond the footprint's half-angle to be seen round; the band forbids standing closer.
        let wall = "[[obstacle]]\nmin = [61.0, 20.0, 0.0]\nmax = [62.0, 40.0, 100.0]\n";
        let scn = cube_scenario(wall);
        let c = camera_coverage(&scn, &[], &CoverageSettings::default());
        assert_eq!(c.fraction, 0.0);
        let f = &c.per_face[0];
        // Behind a wall 1 m off the face, a camera at most r/2 = 15 m aside at distance ~d sees
        // round it by at most 1 m * tan(30 deg) = 0.58 m: the occluded strip is about 20 - 2 * 0.58 m wide.
        let strip = f.occluded_m2 / 60.0;
        assert!(strip > 20.0 - 2.0 * 0.58 - 1.0 && strip < 20.0, "occluded strip {strip} m");
        assert_eq!(f.hidden_by.len(), 1);
        assert!(f.hidden_by[0].0.starts_with("obstacle[0]"), "{:?}", f.hidden_by);
        assert!(c.imageable_fraction == 0.0 && c.occluded_fraction > 0.3);
    }

    #[test]
    fn a_fly_by_outside_the_band_images_nothing() {
        let scn = cube_scenario("");
        let s = CoverageSettings::default();
        // 5 m too far and 5 m too close: outside d +- 2 m.
        for delta in [d() + 5.0, d() - 5.0] {
            let path = sample_path(&[60.0 + delta, -20.0, 15.0], &[[60.0 + delta, 80.0, 15.0]], 10.0, 10.0);
            assert_eq!(camera_coverage(&scn, &path, &s).fraction, 0.0, "delta {delta}");
        }
        // Behind the face's plane (inside the band's distance on the wrong side) images nothing either.
        let path = sample_path(&[-d(), -20.0, 15.0], &[[-d(), 80.0, 15.0]], 10.0, 10.0);
        assert_eq!(camera_coverage(&scn, &path, &s).fraction, 0.0);
    }

    #[test]
    fn the_path_is_sampled_between_steps() {
        let s = sample_path(&[0.0; 3], &[[10.0, 0.0, 0.0], [10.0, 10.0, 0.0]], 1.0, 10.0);
        assert_eq!(s.len(), 21);
        assert!((s[5][0] - 5.0).abs() < 1e-12 && (s[15][1] - 5.0).abs() < 1e-12);
        assert_eq!(s[20], [10.0, 10.0, 0.0]);
        // A fly-by straight on at one step per 10 s still sweeps the face between the steps.
        let scn = cube_scenario("");
        let ends = [[60.0 + d(), -20.0, 15.0], [60.0 + d(), 80.0, 15.0]];
        let steps_only = camera_coverage(&scn, &ends, &CoverageSettings::default());
        assert_eq!(steps_only.fraction, 0.0);
    }
}
