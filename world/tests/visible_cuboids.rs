//! `visible_cuboids` on small scenes worked out by hand: which lateral shift a
//! hidden cuboid is moved by, how far it may go, how its cell is split, what is dropped and what is
//! listed.
//!
//! The scene: a 10 x 20 x 10 m box at the origin searched on its +x face (plane x = 10) from
//! `d = 5` m with a 90 deg camera, so `r(delta) = 2 delta` (camera_model). `ceil(20 / 10) = 2` cells,
//! A (y in [0, 10]) and B (y in [10, 20]), each over z in [0, 10]. Paper mode with a 0.5 m cuboid
//! depth puts each cuboid over its cell laterally at x in [14.75, 15.25] (camera distance 4.75 to
//! 5.25 m), so a test position sees the face points within 4.75-5.25 m of it on each lateral axis,
//! and shifts reach `floor(r(4.75) / 2) = 4` m. A cell's test points are the centres of a 1 m grid
//! (y, z = 0.5, 1.5, ...). A segment from a position at depth `delta` to a point `q` is at
//! `q + (p - q) h / delta` at height `h` over the face; the obstacles below stand at h in [1, 3].

use std::path::Path;

use world::model::cuboids::{scenario_cuboids, search_cuboids, visible_cuboids, CuboidAdjustment, SearchCuboid};
use world::model::geometry::{Aabb, Vec3};
use world::scenario::{CuboidMode, Face, Scenario};

fn scene(obstacles: &[(Vec3, Vec3)]) -> Scenario {
    let obstacles: String = obstacles.iter().map(|(min, max)| format!("[[obstacle]]\nmin = {min:?}\nmax = {max:?}\n")).collect();
    let text = format!(
        "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [100.0, 100.0, 10.0]\n\
         [camera]\nfov_deg = 90.0\n[search]\nhorizon = 5\nweights = [0.3, 0.001, 1.5]\nmax_steps = 10\ncuboid_depth = 0.5\n\
         [[object]]\nmin = [0.0, 0.0, 0.0]\nmax = [10.0, 20.0, 10.0]\ndistance = 5.0\nfaces = [\"+x\"]\n{obstacles}"
    );
    Scenario::parse(&text, Path::new("t.toml")).expect("scenario")
}

/// The paper-mode cuboid of the face cell y in `y`, z in `z`, moved laterally by `shift` (y, z).
fn cuboid(y: [f64; 2], z: [f64; 2], shift: [f64; 2]) -> SearchCuboid {
    SearchCuboid {
        object: 0,
        face: Face::PlusX,
        cell: Aabb::new([10.0, y[0], z[0]], [10.0, y[1], z[1]]),
        bounds: Aabb::new([14.75, y[0] + shift[0], z[0] + shift[1]], [15.25, y[1] + shift[0], z[1] + shift[1]]),
        depth_range: [4.75, 5.25],
    }
}

fn listed(action: &'static str, y: [f64; 2], z: [f64; 2], shift: [f64; 2], hidden_by: &str) -> CuboidAdjustment {
    CuboidAdjustment {
        object: 0,
        face: "+x",
        cell: Aabb::new([10.0, y[0], z[0]], [10.0, y[1], z[1]]),
        action,
        shift: [0.0, shift[0], shift[1]],
        hidden_by: hidden_by.to_string(),
        occluded_fraction: 0.0,
    }
}

const QUARTER: &str = "(a quarter of a hidden cell, which it sees)";
const PLATE: (Vec3, Vec3) = ([12.0, 8.0, 0.0], [13.0, 10.0, 15.0]);
const PLATE_LABEL: &str = "obstacle[0] [12.0, 8.0, 0.0]-[13.0, 10.0, 15.0]";

#[test]
fn the_scene_has_two_paper_cuboids_as_the_helpers_write_them() {
    // Guards the helpers the tests below compare with.
    let scn = scene(&[]);
    let all = search_cuboids(&scn.objects, 90.0, CuboidMode::Paper, 0.5);
    assert_eq!(all, vec![cuboid([0.0, 10.0], [0.0, 10.0], [0.0; 2]), cuboid([10.0, 20.0], [0.0, 10.0], [0.0; 2])]);
    assert_eq!(visible_cuboids(&scn, CuboidMode::Paper), (all, vec![]));
}

/// A fin standing 1-3 m out of the face on the line between the two cells (x in [11, 13], y in
/// [9.7, 10.3], z in [0, 15]) hides points beside it from each cuboid's corners on y = 10: from
/// (14.75, 10, 0) the point (10, 9.5, 0.5) is behind it (at x = 13 the segment is at y = 9.5 + 0.5 *
/// 3 / 4.75 = 9.82, z = 0.18). Each cuboid is moved 1 m away from the fin, A by -1 in y, B by +1:
/// then all of A's positions and points lie at y <= 9.5 < 9.7 (B's at y >= 10.5 > 10.3), so no
/// segment reaches the fin. Of the other shifts of length 1, (0, +-1) along z keep a corner on
/// y = 10 (it sees (10, 9.5, 9.5) through the fin the same way) and the one towards the fin crosses
/// it ((14.75, 11, 0) to (10, 9.5, 0.5) is at y = 9.82 at x = 11). Every point is imageable
/// straight on. Pins that shifts are tried shortest first (ties in (u, v) order), in 1 m steps of
/// both signs along each lateral axis, that the moved cuboid is kept with the shifted bounds and
/// that the move is listed with its shift and the box that hid the cell; `scenario_cuboids` returns
/// the kept ones.
#[test]
fn a_fin_between_two_cells_moves_each_cuboid_one_metre_away_from_it() {
    let scn = scene(&[([11.0, 9.7, 0.0], [13.0, 10.3, 15.0])]);
    let (kept, adjusted) = visible_cuboids(&scn, CuboidMode::Paper);
    let fin = "obstacle[0] [11.0, 9.7, 0.0]-[13.0, 10.3, 15.0]";
    assert_eq!(kept, vec![cuboid([0.0, 10.0], [0.0, 10.0], [-1.0, 0.0]), cuboid([10.0, 20.0], [0.0, 10.0], [1.0, 0.0])]);
    assert_eq!(
        adjusted,
        vec![listed("moved", [0.0, 10.0], [0.0, 10.0], [-1.0, 0.0], fin), listed("moved", [10.0, 20.0], [0.0, 10.0], [1.0, 0.0], fin),]
    );
    assert_eq!(scenario_cuboids(&scn, CuboidMode::Paper), kept);
}

/// The cuboids and adjustments of the plate scene (the plate alone).
fn plate_outcome() -> (Vec<SearchCuboid>, Vec<CuboidAdjustment>) {
    let kept = vec![
        cuboid([0.0, 5.0], [0.0, 5.0], [0.0; 2]),
        cuboid([5.0, 7.5], [0.0, 2.5], [0.0; 2]),
        cuboid([5.0, 7.5], [2.5, 5.0], [0.0; 2]),
        cuboid([0.0, 5.0], [5.0, 10.0], [0.0; 2]),
        cuboid([5.0, 7.5], [5.0, 7.5], [0.0; 2]),
        cuboid([5.0, 7.5], [7.5, 10.0], [0.0; 2]),
        cuboid([10.0, 20.0], [0.0, 10.0], [0.0; 2]),
    ];
    let adjusted = vec![
        listed("split", [0.0, 5.0], [0.0, 5.0], [0.0; 2], QUARTER),
        listed("split", [5.0, 7.5], [0.0, 2.5], [0.0; 2], QUARTER),
        listed("dropped", [7.5, 10.0], [0.0, 2.5], [0.0; 2], PLATE_LABEL),
        listed("split", [5.0, 7.5], [2.5, 5.0], [0.0; 2], QUARTER),
        listed("dropped", [7.5, 10.0], [2.5, 5.0], [0.0; 2], PLATE_LABEL),
        listed("split", [0.0, 5.0], [5.0, 10.0], [0.0; 2], QUARTER),
        listed("split", [5.0, 7.5], [5.0, 7.5], [0.0; 2], QUARTER),
        listed("dropped", [7.5, 10.0], [5.0, 7.5], [0.0; 2], PLATE_LABEL),
        listed("split", [5.0, 7.5], [7.5, 10.0], [0.0; 2], QUARTER),
        listed("dropped", [7.5, 10.0], [7.5, 10.0], [0.0; 2], PLATE_LABEL),
    ];
    (kept, adjusted)
}

/// A plate 2-3 m out of the face over y in [8, 10] (x in [12, 13], all heights) hides the top of
/// cell A from A's cuboid, and no shift within reach clears it. For a shift (u, v), |u|, |v| <= 4:
/// if u <= 0 the corner (14.75, 10 + u, 10 + v) sees (10, 9.5, 9.5) through it (at x = 12,
/// y = 9.5 + (0.5 + u) * 2 / 4.75 is in [8.03, 9.71]); if u >= 1 the centre (15, 5 + u, 5 + v) sees
/// (10, 9.5, 5.5) through it (y = 9.5 + (u - 4.5) * 0.4 in [8.1, 9.3]). The first shift clear of it
/// would be (-5, 0), beyond the reach (positions at y <= 5 only see points within 5.25 m, and
/// (15.25, 5) to (10, 9.5) is at y = 7.79 < 8 at x = 12). So A is split into 5 m quarters:
/// the two at y in [0, 5] see all (every segment stays at y <= 5 < 8) and are kept, listed as
/// splits; the two at y in [5, 10] fail and cannot move (the same two sight lines, to (10, 9.5) and
/// (10, 8.5)), so they are split again into 2.5 m cells: those at y in [5, 7.5] are kept (y <= 7.5
/// < 8), those at y in [7.5, 10] still fail (points 7.92, 8.75, 9.58: u <= 0 the corner on
/// y = 10 + u to 9.58, u >= 1 the centre at 8.75 + u to 7.92, both inside the plate at x = 12) and,
/// split twice already, are dropped, named by the plate. B is untouched and not listed: the plate is
/// among its face's blockers (its hull reaches y = 10 - 5.5), but every segment from B's positions
/// (y >= 10) to its points (y >= 10.5) stays on the plate's open side y >= 10. Pins the reach
/// (`r(d_lo) / 2`), the split count (`MAX_SPLITS` = 2: 10 -> 5 -> 2.5 m), the quarter order and
/// sizes (each quarter's cuboid sized as `search_cuboids` sizes it), which splits are listed and
/// that a cuboid passing at once is not.
#[test]
fn a_plate_no_shift_clears_splits_its_cell_twice_and_drops_what_still_fails() {
    let (kept, adjusted) = visible_cuboids(&scene(&[PLATE]), CuboidMode::Paper);
    let (want_kept, want_adjusted) = plate_outcome();
    assert_eq!(kept, want_kept);
    assert_eq!(adjusted, want_adjusted);
}

/// Face points behind a wall flush with the face (x in [10, 10.5]) cannot be imaged from anywhere:
/// any segment from one leaves through the wall. With the plate scene's plate, one such wall over
/// A's quarter y, z in [0, 5] and one over all of B: that quarter and B, having no imageable point,
/// get no cuboid (a UAV sent there would image nothing) and are listed as `occluded`, the whole of
/// each cell (fraction 1), named by the wall in front of its first point: the straight-on view
/// from (15, 0.5, 0.5) to (10, 0.5, 0.5) crosses wall 1 only (the plate is at y >= 8), the one
/// from (15, 10.5, 0.5) to (10, 10.5, 0.5) wall 2 only (y = 10.5 > 10, the plate's edge). The
/// quarter's entry takes the place of its `split` entry; B's comes last, in B's place. Nothing
/// else changes: the other points stay imageable straight on; walls can only hide more, so what
/// failed on the plate still fails (A on the same two sight lines); and what passed still does:
/// over the last 0.5 m before the face, where the walls are, a line strays from its point by
/// 0.5 / delta of the point's lateral offset from the position (< 0.5 m inside a footprint), too
/// little for the passing quarters' lines (e.g. from y >= 5 to points at y >= 5.42 next to the
/// first wall).
#[test]
fn a_cell_or_quarter_with_nothing_imageable_gets_no_cuboid_and_is_listed_as_occluded() {
    let walls = [PLATE, ([10.0, -1.0, 0.0], [10.5, 5.0, 5.0]), ([10.0, 10.0, 0.0], [10.5, 21.0, 11.0])];
    let (kept, adjusted) = visible_cuboids(&scene(&walls), CuboidMode::Paper);
    let (mut want_kept, mut want_adjusted) = plate_outcome();
    let occluded =
        |y: [f64; 2], z: [f64; 2], by: &str| CuboidAdjustment { occluded_fraction: 1.0, ..listed("occluded", y, z, [0.0; 2], by) };
    let first_quarter = cuboid([0.0, 5.0], [0.0, 5.0], [0.0; 2]);
    let b = cuboid([10.0, 20.0], [0.0, 10.0], [0.0; 2]);
    want_kept.retain(|c| *c != first_quarter && *c != b);
    assert_eq!(want_adjusted[0].cell, first_quarter.cell);
    want_adjusted[0] = occluded([0.0, 5.0], [0.0, 5.0], "obstacle[1] [10.0, -1.0, 0.0]-[10.5, 5.0, 5.0]");
    want_adjusted.push(occluded([10.0, 20.0], [0.0, 10.0], "obstacle[2] [10.0, 10.0, 0.0]-[10.5, 21.0, 11.0]"));
    assert_eq!((want_kept.len(), want_adjusted.len()), (5, 11));
    assert_eq!(kept, want_kept);
    assert_eq!(adjusted, want_adjusted);
}

#[test]
fn a_cuboid_an_obstacle_fills_moves_nearer_in_quarters_when_the_nearer_footprint_cannot_hold_its_cell() {
    // One 22.5 m cell (guaranteed mode: r(20) = 23.09 m >= 22.5 + 2 x 0.25) on the +x face
    // (plane x = 162.5) at d = 20, cuboid depths 20..22 (x 182.5..184.5). The slab x in
    // [183, 186], grown by the 1 m margin to [182, 187], holds all 9 test positions; the band's
    // near end, depths 18..20 (x 180.5..182.5), is free with a clear view. The whole cell would
    // need r(t) >= 23 m, t >= 19.92, leaving less than 0.25 m of depth; a quarter (11.25 m) needs
    // only t >= 10.2, so t = 18 (the band's near end): four cuboids at x 180.5..182.5, each
    // reaching 0.5 (r(18) - 11.25) = 4.77 m either side of its quarter's centre (camera_model).
    let text = "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [20.0, 20.0, 10.0]\n\
        [camera]\nfov_deg = 60.0\n[search]\nhorizon = 10\nweights = [0.3, 0.001, 1.5]\nmax_steps = 10\n\
        [bounds]\nmin = [0.0, 0.0, 0.0]\nmax = [300.0, 300.0, 120.0]\n\
        [[object]]\nmin = [140.0, 140.0, 0.0]\nmax = [162.5, 162.5, 22.5]\ndistance = 20.0\nfaces = [\"+x\"]\n\
        [[obstacle]]\nmin = [183.0, 100.0, 0.0]\nmax = [186.0, 210.0, 80.0]\n";
    let scn = Scenario::parse(text, Path::new("t.toml")).expect("scenario");
    assert_eq!(scn.search.cuboid_mode, CuboidMode::Guaranteed);
    let generated = search_cuboids(&scn.objects, 60.0, CuboidMode::Guaranteed, scn.search.cuboid_depth);
    assert_eq!(generated.len(), 1);
    assert_eq!((generated[0].bounds.min[0], generated[0].bounds.max[0]), (182.5, 184.5));
    let (kept, adjusted) = visible_cuboids(&scn, CuboidMode::Guaranteed);
    assert_eq!(kept.len(), 4, "{kept:?}");
    let w = 0.5 * (2.0 * 18.0 * 30f64.to_radians().tan() - 11.25);
    for (c, (y, z)) in kept.iter().zip([(140.0, 0.0), (151.25, 0.0), (140.0, 11.25), (151.25, 11.25)]) {
        assert_eq!(c.cell, Aabb::new([162.5, y, z], [162.5, y + 11.25, z + 11.25]), "{c:?}");
        assert_eq!(c.depth_range, [18.0, 20.0]);
        assert_eq!((c.bounds.min[0], c.bounds.max[0]), (180.5, 182.5));
        for (a, lo) in [(1, y), (2, z)] {
            assert!((c.bounds.min[a] - (lo + 5.625 - w)).abs() < 1e-9 && (c.bounds.max[a] - (lo + 5.625 + w)).abs() < 1e-9, "{c:?}");
        }
    }
    assert_eq!(adjusted.len(), 1, "{adjusted:?}");
    let a = &adjusted[0];
    assert_eq!((a.action, a.shift, a.occluded_fraction), ("nearer", [-2.0, 0.0, 0.0], 0.0));
    assert_eq!(a.cell, generated[0].cell);
    assert_eq!(a.hidden_by, "obstacle[0] [183.0, 100.0, 0.0]-[186.0, 210.0, 80.0]");
}
