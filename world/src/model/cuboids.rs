//! Search cuboid generation (Sec. VI-A) and the geometric coverage check.
//!
//! Each searched face of an object is split into cells of side at most `r(d)` (camera_model eq.);
//! one search cuboid per cell is placed at camera distance `d` in front of it. Passing through a
//! cuboid images its cell. See `docs/formulation.md` for the two sizing modes.

use serde::Serialize;

use super::camera::{distance_for_footprint, footprint_side};
use super::geometry::{dist, Aabb, Vec3};
use crate::coverage::{
    blockers_of, first_blocker, grown_box_holding, hider_label, imageable, resolution_band, CoverageSettings, FaceGrid, Hider,
};
use crate::scenario::{CuboidMode, Face, ObjectOfInterest, Scenario};

/// Smallest lateral tolerance a `guaranteed` cuboid is given [m]; faces are split one cell finer
/// than the paper's count when needed to keep it.
pub const MIN_LATERAL_TOLERANCE: f64 = 0.25;

/// One search cuboid `C_n`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SearchCuboid {
    /// Index of the object of interest.
    pub object: usize,
    pub face: Face,
    /// The face cell this cuboid images (flat along the face normal).
    pub cell: Aabb,
    /// The cuboid itself.
    pub bounds: Aabb,
    /// Camera distance range `[lo, hi]` from the face plane covered by the cuboid.
    pub depth_range: [f64; 2],
}

impl SearchCuboid {
    /// `x*` of (mission_objective) when this is the nearest unvisited cuboid.
    pub fn centroid(&self) -> Vec3 {
        self.bounds.centre()
    }
}

/// The two axes spanning a face, in a fixed order.
pub fn lateral_axes(axis: usize) -> (usize, usize) {
    match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

/// The face rectangle of `bounds` (a box flat along the face's axis).
pub fn face_rect(bounds: &Aabb, face: Face) -> Aabb {
    let k = face.axis();
    let plane = if face.sign() > 0.0 { bounds.max[k] } else { bounds.min[k] };
    let mut r = *bounds;
    r.min[k] = plane;
    r.max[k] = plane;
    r
}

/// Cells per lateral side: the paper's `ceil(L / r(d))`, and in `guaranteed` mode at least
/// enough that each cell is narrower than the footprint by twice [`MIN_LATERAL_TOLERANCE`].
fn cells_along(length: f64, footprint: f64, mode: CuboidMode) -> usize {
    let usable = match mode {
        CuboidMode::Paper => footprint,
        // A footprint too small for that tolerance (tiny `d` or FoV) keeps half of itself instead.
        CuboidMode::Guaranteed => (footprint - 2.0 * MIN_LATERAL_TOLERANCE).max(0.5 * footprint),
    };
    // A hair of slack so that 60 m / 30 m exactly stays 2 cells.
    ((length / usable) - 1e-9).ceil().max(1.0) as usize
}

/// How many search cuboids [`search_cuboids`] makes for `obj` in `mode`, without making them. It
/// saturates, so a footprint too small to count with (a typo'd distance) gives `usize::MAX`
/// rather than an overflow.
pub fn cuboid_count(obj: &ObjectOfInterest, fov_deg: f64, mode: CuboidMode) -> usize {
    let r = footprint_side(obj.distance, fov_deg); // (camera_model)
    obj.faces
        .iter()
        .map(|&face| {
            let (ni, nj) = face_cells(obj, face, r, mode);
            ni.saturating_mul(nj)
        })
        .fold(0, usize::saturating_add)
}

/// Cells of `face` along its two lateral axes, for footprint side `r`.
fn face_cells(obj: &ObjectOfInterest, face: Face, r: f64, mode: CuboidMode) -> (usize, usize) {
    let (i, j) = lateral_axes(face.axis());
    let size = obj.bounds.size();
    (cells_along(size[i], r, mode), cells_along(size[j], r, mode))
}

/// All search cuboids of all objects, in object, face, cell order.
pub fn search_cuboids(objects: &[ObjectOfInterest], fov_deg: f64, mode: CuboidMode, depth: f64) -> Vec<SearchCuboid> {
    let mut out = Vec::new();
    for (oi, obj) in objects.iter().enumerate() {
        let r = footprint_side(obj.distance, fov_deg); // (camera_model)
        for &face in &obj.faces {
            let k = face.axis();
            let (i, j) = lateral_axes(k);
            let size = obj.bounds.size();
            let (ni, nj) = face_cells(obj, face, r, mode);
            let (si, sj) = (size[i] / ni as f64, size[j] / nj as f64);
            let rect = face_rect(&obj.bounds, face);
            let plane = rect.min[k];
            let (lo, hi) = match mode {
                // Never closer than `d`: the footprint is smallest at the near side.
                CuboidMode::Guaranteed => (obj.distance, obj.distance + depth),
                // Centred on d, but never reaching closer than d/2 to the face (nor into the object).
                CuboidMode::Paper => ((obj.distance - 0.5 * depth).max(0.5 * obj.distance), obj.distance + 0.5 * depth),
            };
            for a in 0..ni {
                for b in 0..nj {
                    let mut cell = rect;
                    cell.min[i] = obj.bounds.min[i] + a as f64 * si;
                    cell.max[i] = cell.min[i] + si;
                    cell.min[j] = obj.bounds.min[j] + b as f64 * sj;
                    cell.max[j] = cell.min[j] + sj;
                    let mut cub = cell;
                    let (n0, n1) = (plane + face.sign() * lo, plane + face.sign() * hi);
                    cub.min[k] = n0.min(n1);
                    cub.max[k] = n0.max(n1);
                    if mode == CuboidMode::Guaranteed {
                        // Footprint at distance lo is r(lo) >= cell side; the camera centre may move
                        // laterally by (r(lo) - s)/2 and the footprint still contains the cell.
                        let r_lo = footprint_side(lo, fov_deg);
                        let (wi, wj) = (0.5 * (r_lo - si), 0.5 * (r_lo - sj));
                        let (ci, cj) = (0.5 * (cell.min[i] + cell.max[i]), 0.5 * (cell.min[j] + cell.max[j]));
                        cub.min[i] = ci - wi;
                        cub.max[i] = ci + wi;
                        cub.min[j] = cj - wj;
                        cub.max[j] = cj + wj;
                    }
                    out.push(SearchCuboid { object: oi, face, cell, bounds: cub, depth_range: [lo, hi] });
                }
            }
        }
    }
    out
}

/// A cuboid from which its cell could not be fully seen, and what was done with it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CuboidAdjustment {
    pub object: usize,
    pub face: &'static str,
    /// The face cell of the cuboid.
    pub cell: Aabb,
    /// `moved` (by `shift`, to where it sees every imageable point of the cell), `split` (a
    /// quarter of a hidden cell, given its own cuboid, which sees it), `nearer` (an obstacle
    /// fills the cuboid: it is moved by `shift` along the normal to the near end of the
    /// resolution band, in `guaranteed` mode as one cuboid per quarter of the cell when the
    /// nearer footprint cannot hold the whole cell), `occluded` (no admissible position images
    /// any point of the cell: no cuboid) or `dropped` (none of these).
    pub action: &'static str,
    /// Shift of a moved cuboid's centre [m] (zero when dropped): lateral when `moved`, along the
    /// face normal when `nearer`.
    pub shift: Vec3,
    /// The box that hid the cell from the generated cuboid.
    pub hidden_by: String,
    /// Share of the cell that no admissible position can image (not asked of any cuboid).
    pub occluded_fraction: f64,
}

/// Spacing of the cell points tested from a cuboid [m].
const CELL_TEST_GRID_M: f64 = 1.0;
/// Step of the lateral shifts tried for a cuboid that cannot see its cell [m].
const SHIFT_STEP_M: f64 = 1.0;

/// Where the cell is hidden from the cuboid `bounds`: tested from its 8 corners and centre (those
/// inside a grown keep-out box are skipped: the UAV is never there), on the cell's imageable
/// points `targets`. Every target inside a test position's footprint `r(delta)` (camera_model)
/// must be in line of sight, and in `guaranteed` mode every target must be inside it.
fn hidden_from(scn: &Scenario, grid: &FaceGrid, bounds: &Aabb, targets: &[Vec3], blockers: &[usize], mode: CuboidMode) -> Option<usize> {
    let boxes = scn.keep_out_boxes();
    let margin = scn.agent.safety_margin;
    let (i, j) = lateral_axes(grid.face.axis());
    for p in test_positions(bounds).filter(|p| grown_box_holding(&boxes, margin, p).is_none()) {
        let half = 0.5 * footprint_side(grid.depth_of(&p), scn.camera.fov_deg) + 1e-9;
        for q in targets {
            let inside = (q[i] - p[i]).abs() <= half && (q[j] - p[j]).abs() <= half;
            if !inside && mode == CuboidMode::Guaranteed {
                // The footprint no longer holds the cell: the nearest box in the way is still the reason.
                return Some(first_blocker(&p, &grid.point(0, 0), &boxes, blockers).unwrap_or(usize::MAX));
            }
            if inside {
                if let Some(n) = first_blocker(&p, q, &boxes, blockers) {
                    return Some(n);
                }
            }
        }
    }
    None
}

/// The test grid of cuboid `c`'s cell and the boxes that can stand between its zone and the face.
fn cell_test_grid(scn: &Scenario, c: &SearchCuboid) -> (FaceGrid, Vec<usize>) {
    let grid = FaceGrid::new(c.object, c.face, &c.cell, CELL_TEST_GRID_M);
    let blockers = blockers_of(scn, &grid, resolution_band(scn.objects[c.object].distance, scn.search.cuboid_depth));
    (grid, blockers)
}

/// Every point of `grid` and whether some admissible position images it ([`imageable`]).
fn imageable_points(scn: &Scenario, grid: &FaceGrid, blockers: &[usize]) -> (Vec<Vec3>, Vec<Result<(), Hider>>) {
    let settings = CoverageSettings::default();
    let points: Vec<Vec3> = (0..grid.n[0]).flat_map(|a| (0..grid.n[1]).map(move |b| (a, b))).map(|(a, b)| grid.point(a, b)).collect();
    let verdicts = points.iter().map(|q| imageable(scn, grid, q, blockers, &settings)).collect();
    (points, verdicts)
}

/// Where in cuboid `c` the UAV should aim when its centre is inside a grown keep-out box: the free
/// point of a 7 x 7 x 7 grid of the cuboid, nearest its centre, from which every imageable point of
/// the cell is inside the footprint and in line of sight. `None` when the centre is free (aim at
/// it) or no grid point sees the whole cell (aim at the nearest free point, as before).
///
/// The nearest free point alone may not see the cell: where an obstacle fills part of the cuboid,
/// the part of the cell behind the obstacle's corner is seen only from farther along the face.
pub fn vantage(scn: &Scenario, c: &SearchCuboid) -> Option<Vec3> {
    let boxes = scn.keep_out_boxes();
    let margin = scn.agent.safety_margin;
    let centre = c.bounds.centre();
    grown_box_holding(&boxes, margin, &centre)?;
    let (grid, blockers) = cell_test_grid(scn, c);
    let (points, verdicts) = imageable_points(scn, &grid, &blockers);
    let targets: Vec<Vec3> = points.iter().zip(&verdicts).filter(|(_, v)| v.is_ok()).map(|(q, _)| *q).collect();
    let (i, j) = lateral_axes(c.face.axis());
    let mut candidates: Vec<Vec3> =
        c.bounds.grid_points(6).filter(|p| scn.bounds.contains(p, 0.0) && grown_box_holding(&boxes, margin, p).is_none()).collect();
    candidates.sort_by(|a, b| dist(a, &centre).total_cmp(&dist(b, &centre)));
    candidates.into_iter().find(|p| {
        let half = 0.5 * footprint_side(grid.depth_of(p), scn.camera.fov_deg);
        targets
            .iter()
            .all(|q| (q[i] - p[i]).abs() <= half && (q[j] - p[j]).abs() <= half && first_blocker(p, q, &boxes, &blockers).is_none())
    })
}

/// The cuboid of `cell` (a flat face cell) at camera distances `depth_range`, sized as
/// [`search_cuboids`] sizes it in `mode`.
fn cuboid_for(object: usize, face: Face, cell: Aabb, depth_range: [f64; 2], mode: CuboidMode, fov_deg: f64) -> SearchCuboid {
    let k = face.axis();
    let (i, j) = lateral_axes(k);
    let plane = cell.min[k];
    let mut cub = cell;
    let (n0, n1) = (plane + face.sign() * depth_range[0], plane + face.sign() * depth_range[1]);
    cub.min[k] = n0.min(n1);
    cub.max[k] = n0.max(n1);
    if mode == CuboidMode::Guaranteed {
        let r_lo = footprint_side(depth_range[0], fov_deg); // (camera_model)
        for a in [i, j] {
            let (c, w) = (0.5 * (cell.min[a] + cell.max[a]), 0.5 * (r_lo - (cell.max[a] - cell.min[a])));
            cub.min[a] = c - w;
            cub.max[a] = c + w;
        }
    }
    SearchCuboid { object, face, cell, bounds: cub, depth_range }
}

/// Times a hidden cell is split into quarters before its cuboid is dropped (30 m -> 7.5 m cells).
const MAX_SPLITS: usize = 2;

/// The scenario's search cuboids with none that cannot see its cell: each
/// cuboid of [`search_cuboids`] is tested with [`hidden_from`] against the points of its cell that
/// some admissible position can image ([`imageable`]). One that fails is moved laterally by the
/// smallest shift (1 m steps, up to half a footprint) that passes and keeps its centre out of the
/// grown keep-out boxes; else its cell is split into quarters, each with its own cuboid, tested
/// the same way (at most [`MAX_SPLITS`] times); what still fails is dropped. A cell or quarter with
/// nothing imageable gets no cuboid. A cuboid an obstacle fills ([`swallowed`]) is moved nearer
/// the face ([`nearer`]) where the band leaves room, else kept for the mission to report
/// unreachable. Every change is listed.
pub fn visible_cuboids(scn: &Scenario, mode: CuboidMode) -> (Vec<SearchCuboid>, Vec<CuboidAdjustment>) {
    let mut kept = Vec::new();
    let mut adjustments = Vec::new();
    for c in search_cuboids(&scn.objects, scn.camera.fov_deg, mode, scn.search.cuboid_depth) {
        place_visible(scn, mode, c, 0, &mut kept, &mut adjustments);
    }
    (kept, adjustments)
}

fn place_visible(
    scn: &Scenario,
    mode: CuboidMode,
    c: SearchCuboid,
    splits: usize,
    kept: &mut Vec<SearchCuboid>,
    adjustments: &mut Vec<CuboidAdjustment>,
) {
    let boxes = scn.keep_out_boxes();
    let margin = scn.agent.safety_margin;
    let (grid, blockers) = cell_test_grid(scn, &c);
    if blockers.is_empty() {
        kept.push(c);
        return;
    }
    let (points, verdicts) = imageable_points(scn, &grid, &blockers);
    let targets: Vec<Vec3> = points.iter().zip(&verdicts).filter(|(_, v)| v.is_ok()).map(|(q, _)| *q).collect();
    if targets.is_empty() {
        // No admissible position images any point of the cell: a cuboid would only send the UAV
        // where it sees nothing, so none is kept, and the cell is listed with what hides it.
        let hider = verdicts.iter().find_map(|v| v.err()).unwrap_or(Hider::Bounds);
        adjustments.push(adjustment(scn, &c, "occluded", [0.0; 3], Hidden::By(hider), &targets, &points));
        return;
    }
    if let Some(filler) = swallowed(scn, &c.bounds) {
        // The UAV can never be in this cuboid; a nearer one may see the cell from the free part
        // of the band. Failing that it is kept, for the mission to report it unreachable, naming
        // the box: shifting and splitting it as a hidden cell cost more than it gained
        // (docs/performance.md, "Cuboids an obstacle fills").
        match nearer(scn, mode, &c, &grid, &targets, &blockers) {
            Some((near, shift)) => {
                adjustments.push(adjustment(scn, &c, "nearer", shift, Hidden::By(Hider::Box(filler)), &targets, &points));
                kept.extend(near);
            }
            None => kept.push(c),
        }
        return;
    }
    let Some(hider) = hidden_from(scn, &grid, &c.bounds, &targets, &blockers, mode) else {
        if splits > 0 {
            adjustments.push(adjustment(scn, &c, "split", [0.0; 3], Hidden::Seen, &targets, &points));
        }
        kept.push(c);
        return;
    };
    let (i, j) = lateral_axes(c.face.axis());
    let reach = (0.5 * footprint_side(c.depth_range[0], scn.camera.fov_deg) / SHIFT_STEP_M).floor() as i64;
    let mut shifts: Vec<(i64, i64)> =
        (-reach..=reach).flat_map(|u| (-reach..=reach).map(move |v| (u, v))).filter(|s| *s != (0, 0)).collect();
    shifts.sort_by_key(|(u, v)| (u * u + v * v, *u, *v));
    let moved = shifts.into_iter().find_map(|(u, v)| {
        let mut shift = [0.0; 3];
        shift[i] = u as f64 * SHIFT_STEP_M;
        shift[j] = v as f64 * SHIFT_STEP_M;
        let b = Aabb::new([0, 1, 2].map(|k| c.bounds.min[k] + shift[k]), [0, 1, 2].map(|k| c.bounds.max[k] + shift[k]));
        let free = !boxes.iter().any(|o| o.inflated(margin).contains(&b.centre(), 0.0));
        (free && hidden_from(scn, &grid, &b, &targets, &blockers, mode).is_none()).then_some((b, shift))
    });
    if let Some((bounds, shift)) = moved {
        adjustments.push(adjustment(scn, &c, "moved", shift, Hidden::from_test(hider), &targets, &points));
        kept.push(SearchCuboid { bounds, ..c });
        return;
    }
    if splits < MAX_SPLITS {
        for q in quarters(&c.cell, i, j) {
            let sub = cuboid_for(c.object, c.face, q, c.depth_range, mode, scn.camera.fov_deg);
            place_visible(scn, mode, sub, splits + 1, kept, adjustments);
        }
        return;
    }
    adjustments.push(adjustment(scn, &c, "dropped", [0.0; 3], Hidden::from_test(hider), &targets, &points));
}

/// The four quarters of a flat face cell, `(i, j)` its lateral axes.
fn quarters(cell: &Aabb, i: usize, j: usize) -> [Aabb; 4] {
    let mid = [0.5 * (cell.min[i] + cell.max[i]), 0.5 * (cell.min[j] + cell.max[j])];
    [(true, true), (false, true), (true, false), (false, false)].map(|(lo_i, lo_j)| {
        let mut q = *cell;
        if lo_i {
            q.max[i] = mid[0]
        } else {
            q.min[i] = mid[0]
        }
        if lo_j {
            q.max[j] = mid[1]
        } else {
            q.min[j] = mid[1]
        }
        q
    })
}

/// The test positions of [`hidden_from`] (the 8 corners and the centre of `bounds`).
fn test_positions(bounds: &Aabb) -> impl Iterator<Item = Vec3> + '_ {
    (0..8).map(|c| [0, 1, 2].map(|a| if c >> a & 1 == 1 { bounds.max[a] } else { bounds.min[a] })).chain([bounds.centre()])
}

/// The grown keep-out box (index into [`Scenario::keep_out_boxes`]) that holds the centre of a
/// cuboid every one of whose test positions is inside a grown box: the UAV is never there, and
/// [`hidden_from`] would have no position to test.
fn swallowed(scn: &Scenario, bounds: &Aabb) -> Option<usize> {
    let boxes = scn.keep_out_boxes();
    let holder = |p: &Vec3| grown_box_holding(&boxes, scn.agent.safety_margin, p);
    // The centre is one of the test positions: its box is the answer when all are held.
    let centre = holder(&bounds.centre())?;
    test_positions(bounds).all(|p| holder(&p).is_some()).then_some(centre)
}

/// A swallowed cuboid `c` moved along the normal to the near end of the resolution band, depths
/// `[t, lo]` with `lo` its own near depth, and the shift of its centre. In `guaranteed` mode `t`
/// is the nearest depth whose footprint still holds the cell with [`MIN_LATERAL_TOLERANCE`] a
/// side (camera_model); where that leaves no depth, the cell's quarters are tried. Every new
/// cuboid must have its centre out of the grown boxes and see its imageable points
/// ([`hidden_from`]); quarters with no imageable point get none. `None` if any fails.
fn nearer(
    scn: &Scenario,
    mode: CuboidMode,
    c: &SearchCuboid,
    grid: &FaceGrid,
    targets: &[Vec3],
    blockers: &[usize],
) -> Option<(Vec<SearchCuboid>, Vec3)> {
    let fov = scn.camera.fov_deg;
    let band = resolution_band(scn.objects[c.object].distance, scn.search.cuboid_depth);
    let [lo, hi] = c.depth_range;
    let k = c.face.axis();
    let (i, j) = lateral_axes(k);
    let side = (c.cell.max[i] - c.cell.min[i]).max(c.cell.max[j] - c.cell.min[j]);
    let start = |s: f64| match mode {
        CuboidMode::Paper => band[0],
        CuboidMode::Guaranteed => band[0].max(distance_for_footprint(s + 2.0 * MIN_LATERAL_TOLERANCE, fov)),
    };
    // Thinner than this along the normal, a cuboid leaves the MPC nothing to aim at.
    const MIN_DEPTH_M: f64 = 0.25;
    let (cells, t) = if start(side) <= lo - MIN_DEPTH_M {
        (vec![c.cell], start(side))
    } else if mode == CuboidMode::Guaranteed && start(0.5 * side) <= lo - MIN_DEPTH_M {
        (quarters(&c.cell, i, j).to_vec(), start(0.5 * side))
    } else {
        return None;
    };
    let boxes = scn.keep_out_boxes();
    let mut near = Vec::new();
    for cell in cells {
        let own: Vec<Vec3> = targets
            .iter()
            .filter(|q| (cell.min[i]..=cell.max[i]).contains(&q[i]) && (cell.min[j]..=cell.max[j]).contains(&q[j]))
            .copied()
            .collect();
        if own.is_empty() {
            continue;
        }
        let n = cuboid_for(c.object, c.face, cell, [t, lo], mode, fov);
        let free = grown_box_holding(&boxes, scn.agent.safety_margin, &n.bounds.centre()).is_none();
        if !free || hidden_from(scn, grid, &n.bounds, &own, blockers, mode).is_some() {
            return None;
        }
        near.push(n);
    }
    if near.is_empty() {
        return None;
    }
    let mut shift = [0.0; 3];
    shift[k] = c.face.sign() * 0.5 * (t - hi); // centre depth (t + lo)/2 against (lo + hi)/2
    Some((near, shift))
}

/// What an adjustment names as hiding its cell.
enum Hidden {
    /// The result of [`imageable`] for every point of a cell that nothing images.
    By(Hider),
    /// The footprint: in `guaranteed` mode the cell is wider than it ([`hidden_from`]'s `usize::MAX`).
    Footprint,
    /// Nothing: a quarter of a hidden cell that its own cuboid sees.
    Seen,
}

impl Hidden {
    /// From [`hidden_from`]'s answer: a keep-out box index, or `usize::MAX` for the footprint.
    fn from_test(n: usize) -> Self {
        if n == usize::MAX {
            Hidden::Footprint
        } else {
            Hidden::By(Hider::Box(n))
        }
    }
}

fn adjustment(
    scn: &Scenario,
    c: &SearchCuboid,
    action: &'static str,
    shift: Vec3,
    hidden: Hidden,
    targets: &[Vec3],
    points: &[Vec3],
) -> CuboidAdjustment {
    let hidden_by = match hidden {
        Hidden::By(h) => hider_label(scn, h),
        Hidden::Footprint => "the footprint (the cell is wider than it)".into(),
        Hidden::Seen => "(a quarter of a hidden cell, which it sees)".into(),
    };
    CuboidAdjustment {
        object: c.object,
        face: c.face.name(),
        cell: c.cell,
        action,
        shift,
        hidden_by,
        occluded_fraction: 1.0 - targets.len() as f64 / points.len().max(1) as f64,
    }
}

/// The search cuboids the mission plans with: [`visible_cuboids`] of the scenario (or map).
pub fn scenario_cuboids(scn: &Scenario, mode: CuboidMode) -> Vec<SearchCuboid> {
    visible_cuboids(scn, mode).0
}

/// Area of the union of axis-aligned rectangles `[x0, x1] x [y0, y1]` (coordinate compression).
pub fn union_area(rects: &[[f64; 4]]) -> f64 {
    if rects.is_empty() {
        return 0.0;
    }
    let mut xs: Vec<f64> = rects.iter().flat_map(|r| [r[0], r[1]]).collect();
    let mut ys: Vec<f64> = rects.iter().flat_map(|r| [r[2], r[3]]).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    ys.sort_by(f64::total_cmp);
    ys.dedup();
    let mut area = 0.0;
    for xw in xs.windows(2) {
        let xm = 0.5 * (xw[0] + xw[1]);
        for yw in ys.windows(2) {
            let ym = 0.5 * (yw[0] + yw[1]);
            if rects.iter().any(|r| xm > r[0] && xm < r[1] && ym > r[2] && ym < r[3]) {
                area += (xw[1] - xw[0]) * (yw[1] - yw[0]);
            }
        }
    }
    area
}

/// Coverage of the searched faces by the camera footprints of the given positions.
#[derive(Clone, Debug, Serialize)]
pub struct Coverage {
    /// Imaged fraction of all searched face area, in [0, 1].
    pub fraction: f64,
    /// Per object and face: (object, face, imaged fraction).
    pub per_face: Vec<(usize, Face, f64)>,
}

/// Fraction of the searched face area imaged from `positions`, computed geometrically.
///
/// A position images a face when it lies inside one of that face's search cuboids (there the
/// camera is aligned with the face normal, Sec. IV-B); it then sees the square of side
/// `r(delta)` centred on its projection, `delta` its distance to the face plane (camera_model).
pub fn coverage(objects: &[ObjectOfInterest], cuboids: &[SearchCuboid], fov_deg: f64, positions: &[Vec3]) -> Coverage {
    let mut per_face = Vec::new();
    let (mut covered, mut total) = (0.0, 0.0);
    for (oi, obj) in objects.iter().enumerate() {
        for &face in &obj.faces {
            let k = face.axis();
            let (i, j) = lateral_axes(k);
            let rect = face_rect(&obj.bounds, face);
            let plane = rect.min[k];
            let face_area = (rect.max[i] - rect.min[i]) * (rect.max[j] - rect.min[j]);
            let mut prints = Vec::new();
            for p in positions {
                let inside = cuboids.iter().any(|c| c.object == oi && c.face == face && c.bounds.contains(p, 1e-6));
                let delta = face.sign() * (p[k] - plane);
                if !inside || delta <= 0.0 {
                    continue;
                }
                let half = 0.5 * footprint_side(delta, fov_deg);
                let clip = [
                    (p[i] - half).max(rect.min[i]),
                    (p[i] + half).min(rect.max[i]),
                    (p[j] - half).max(rect.min[j]),
                    (p[j] + half).min(rect.max[j]),
                ];
                if clip[0] < clip[1] && clip[2] < clip[3] {
                    prints.push(clip);
                }
            }
            let a = union_area(&prints);
            per_face.push((oi, face, a / face_area));
            covered += a;
            total += face_area;
        }
    }
    Coverage { fraction: if total > 0.0 { covered / total } else { 1.0 }, per_face }
}

#[cfg(test)]
mod tests;
