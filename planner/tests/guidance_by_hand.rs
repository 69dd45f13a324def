//! `search::guidance` on small grids computed by hand: the collision-free path lengths, the
//! free cell chosen for a point inside a blocked cell, the carrot behind a wall, a goal inside a
//! keep-out box, a goal that no path reaches, a grid away from the origin and points beyond the grid.
//!
//! Every grid has 2 m cells over `[0, 24] x [0, 20] x [0, 6]` (12 x 10 x 3 cells; cell `(i, j, l)`
//! has its centre at `(2 i + 1, 2 j + 1, 2 l + 1)`). A cell is blocked when its centre lies within
//! half a cell diagonal (`sqrt(3)` m) of a keep-out box. The keep-out boxes span every height, so
//! the shortest paths stay in the layer of their ends, where a step to one of the 8 neighbours
//! costs 2 m straight and `2 sqrt(2)` m diagonally: the grid distance of a move of `(dx, dy)`
//! cells (`dx <= dy`) is `2 (sqrt(2) dx + (dy - dx))` m.

use planner::search::guidance::Guidance;
use world::model::geometry::{dist, Aabb, Vec3};

const CELL: f64 = 2.0;

fn area() -> Aabb {
    Aabb::new([0.0, 0.0, 0.0], [24.0, 20.0, 6.0])
}

/// Distances come from f32 fields: 1e-4 m is far below any difference a wrong cell would make.
fn assert_close(got: f64, want: f64, what: &str) {
    assert!((got - want).abs() <= 1e-4, "{what}: {got} m, by hand {want} m");
}

/// A thin wall at x = 11 (0.2 m thick) from below the grid to y = 14: it blocks the cells of
/// column i = 5 for j = 0..=7 (centres y = 1..15, the last 1 m past its end, within sqrt(3));
/// the gap is j = 8, 9. Target 0 at the centre of cell (1, 1, 1), target 1 at that of (10, 8, 1).
fn wall_grid() -> Guidance {
    let wall = Aabb::new([10.9, -1.0, -10.0], [11.1, 14.0, 10.0]);
    Guidance::new(area(), &[wall], &[[3.0, 3.0, 3.0], [21.0, 17.0, 3.0]], CELL)
}

#[test]
fn line_of_sight_is_blocked_by_the_wall_only() {
    let g = wall_grid();
    let p = [17.0, 3.0, 3.0];
    assert!(!g.line_of_sight(&p, &[3.0, 3.0, 3.0]), "straight through the wall");
    assert!(g.line_of_sight(&p, &[13.0, 15.0, 3.0]), "on the same side of the wall");
    // Past the wall's end (y = 14): the segment to (11, 17) stays above y = 16.7 where x <= 11.1.
    assert!(g.line_of_sight(&p, &[11.0, 17.0, 3.0]));
    assert!(!g.line_of_sight(&p, &[9.0, 15.0, 3.0]), "crosses the wall at y = 11.9 .. 12.2");
}

#[test]
fn a_visible_target_is_the_straight_line_and_its_centroid() {
    let g = wall_grid();
    let p = [17.0, 3.0, 3.0];
    // The grid path of (2, 7) cells would be 2 (2 sqrt(2) + 5) = 15.66 m; in sight it is the
    // straight line, sqrt(4^2 + 14^2) = 14.56 m.
    assert_close(g.path_length(1, &p), 212f64.sqrt(), "target 1 in sight");
    assert_eq!(g.target_point(1, &p), [21.0, 17.0, 3.0]);
}

#[test]
fn the_path_round_the_wall_has_its_hand_computed_length() {
    let g = wall_grid();
    // From cell (8, 1) to cell (1, 1) through the gap at (5, 8): (3, 7) cells to (5, 8), then
    // (4, 7): 2 (7 sqrt(2) + 7) m. The straight line would be 14 m.
    let p = [17.0, 3.0, 3.0];
    assert_close(g.path_length(0, &p), 14.0 * 2f64.sqrt() + 14.0, "from the centre of (8, 1)");
    // From (13, 7) (cell (6, 3)): (1, 5) to (5, 8) then (4, 7): 2 (5 sqrt(2) + 7) m.
    assert_close(g.path_length(0, &[13.0, 7.0, 3.0]), 10.0 * 2f64.sqrt() + 14.0, "from the centre of (6, 3)");
}

#[test]
fn a_point_in_a_blocked_cell_at_the_grid_edge_uses_the_nearest_free_cell() {
    let g = wall_grid();
    // (11.4, 1.2, 3) is in blocked cell (5, 0, 1) on the grid's y = 0 edge. Of the free cells
    // around it the centre (13, 1, 3) of (6, 0, 1) is nearest (sqrt(2.6) m; (13, 3, 3) and
    // (9, 1, 3) are sqrt(5.8) m away). From there: (1, 8) cells to (5, 8), then (4, 7):
    // 2 (5 sqrt(2) + 10) m, plus the sqrt(2.6) m to the point.
    let p = [11.4, 1.2, 3.0];
    assert!(!g.line_of_sight(&p, &[3.0, 3.0, 3.0]));
    assert_close(g.path_length(0, &p), 10.0 * 2f64.sqrt() + 20.0 + 2.6f64.sqrt(), "from inside the wall's margin");
}

#[test]
fn behind_the_wall_the_carrot_is_the_last_visible_cell_of_the_shortest_path() {
    let g = wall_grid();
    let p = [17.0, 3.0, 3.0];
    // The steepest descent from (8, 1) runs (7, 2), (6, 3) .. (6, 7), (5, 8), (4, 7). All are in
    // sight up to the gap cell (5, 8), centre (11, 17); (4, 7), centre (9, 15), is behind the wall.
    let c = g.target_point(0, &p);
    assert_eq!(c, [11.0, 17.0, 3.0]);
    assert!(g.line_of_sight(&p, &c));
}

/// A goal inside a keep-out box: the box [9.2, 10.8]^2 blocks cells i, j in {4, 5}, so the goal
/// (10.4, 10.2) sits in blocked cell (5, 5, 1), and the field starts from the free cell whose
/// centre is nearest: (13, 11, 3) of (6, 5, 1), sqrt(2.6^2 + 0.8^2) = sqrt(7.4) m away (the next,
/// (13, 9) and (11, 13), are sqrt(8.2) m away).
fn boxed_goal_grid() -> Guidance {
    let keep_out = Aabb::new([9.2, 9.2, -10.0], [10.8, 10.8, 10.0]);
    Guidance::new(area(), &[keep_out], &[[10.4, 10.2, 3.0]], CELL)
}

#[test]
fn a_goal_inside_a_keep_out_box_is_reached_through_its_nearest_free_cell() {
    let g = boxed_goal_grid();
    let p = [19.0, 11.0, 3.0];
    assert!(!g.line_of_sight(&p, &[10.4, 10.2, 3.0]));
    // Three straight cells from (9, 5) to (6, 5), plus the start cell's distance to the goal.
    assert_close(g.path_length(0, &p), 6.0 + 7.4f64.sqrt(), "to the boxed goal");
    // The descent ends at the start cell (every neighbour is farther from the goal): the carrot
    // is its centre, not a cell beyond it.
    assert_eq!(g.target_point(0, &p), [13.0, 11.0, 3.0]);
}

#[test]
fn a_goal_no_path_reaches_has_an_infinite_length_and_the_carrot_stays_put() {
    // A closed ring of thin walls at x = 7, x = 15, y = 7 and y = 15 (each blocking one row or
    // column of cells, 3..=7 of the other axis) round the goal (11, 11, 3) in cell (5, 5, 1).
    let ring = [
        Aabb::new([6.9, 6.9, -10.0], [7.1, 15.1, 10.0]),
        Aabb::new([14.9, 6.9, -10.0], [15.1, 15.1, 10.0]),
        Aabb::new([6.9, 6.9, -10.0], [15.1, 7.1, 10.0]),
        Aabb::new([6.9, 14.9, -10.0], [15.1, 15.1, 10.0]),
    ];
    let g = Guidance::new(area(), &ring, &[[11.0, 11.0, 3.0]], CELL);
    let p = [21.0, 11.0, 3.0];
    assert_eq!(g.path_length(0, &p), f64::INFINITY);
    // No cell outside the ring is nearer the goal than another: the carrot is the UAV's own cell.
    assert_eq!(g.target_point(0, &p), [21.0, 11.0, 3.0]);
    // Inside the ring the goal is reached as usual: in sight, the straight line.
    let inside: Vec3 = [9.0, 13.0, 3.0];
    assert_close(g.path_length(0, &inside), dist(&inside, &[11.0, 11.0, 3.0]), "inside the ring");
}

/// The wall grid moved by (100, 200, 0): the cells are found from the grid's own origin, so every
/// length is the one of the grid at the origin (from (117, 203, 3), the centre of cell (8, 1, 1):
/// 2 (7 sqrt(2) + 7) m, as in `the_path_round_the_wall_has_its_hand_computed_length`).
#[test]
fn a_grid_away_from_the_origin_finds_its_cells_from_its_own_corner() {
    let shift = |p: Vec3| [p[0] + 100.0, p[1] + 200.0, p[2]];
    let area = Aabb::new(shift([0.0, 0.0, 0.0]), shift([24.0, 20.0, 6.0]));
    let wall = Aabb::new(shift([10.9, -1.0, -10.0]), shift([11.1, 14.0, 10.0]));
    let g = Guidance::new(area, &[wall], &[shift([3.0, 3.0, 3.0])], CELL);
    let p = shift([17.0, 3.0, 3.0]);
    assert!(!g.line_of_sight(&p, &shift([3.0, 3.0, 3.0])));
    assert_close(g.path_length(0, &p), 14.0 * 2f64.sqrt() + 14.0, "from the centre of (8, 1), moved");
    assert_eq!(g.target_point(0, &p), shift([11.0, 17.0, 3.0]), "the carrot at the gap, moved");
}

/// A point beyond the grid's +x edge, (30, 3, 3), is taken to the edge cell of its row, (11, 1, 1),
/// centre (23, 3, 3), not to a cell of another row: from (11, 1) to the gap (5, 8) is (6, 7) cells,
/// then (4, 7) to (1, 1), so 2 (10 sqrt(2) + 4) m, plus the 7 m from the point to the cell's centre.
#[test]
fn a_point_beyond_the_grid_is_taken_to_the_nearest_edge_cell() {
    let g = wall_grid();
    let p = [30.0, 3.0, 3.0];
    assert!(!g.line_of_sight(&p, &[3.0, 3.0, 3.0]));
    assert_close(g.path_length(0, &p), 20.0 * 2f64.sqrt() + 8.0 + 7.0, "from beyond the +x edge");
    // Above the grid (z = 9, beyond its 6 m): the top cell (8, 1, 2), centre (17, 3, 5), one layer
    // above the target's. The path of `the_path_round_the_wall_has_its_hand_computed_length` with
    // one of its seven diagonal moves also down a layer (2 sqrt(3) m instead of 2 sqrt(2), the
    // cheapest way to change layers): 2 (6 sqrt(2) + sqrt(3) + 7) m, plus the 4 m up to the point.
    let q = [17.0, 3.0, 9.0];
    let by_hand = 2.0 * (6.0 * 2f64.sqrt() + 3f64.sqrt() + 7.0) + 4.0;
    assert_close(g.path_length(0, &q), by_hand, "from above the grid");
}

/// The free cell nearest a blocked one can lie on the -x side: (10.6, 1.2, 3) is in blocked cell
/// (5, 0, 1); the centre (9, 1, 3) of (4, 0, 1) is sqrt(2.6) m away, (13, 1, 3) of (6, 0, 1)
/// sqrt(5.8) m. Target 1 (cell (10, 8, 1)) is behind the wall; from (4, 0) its field runs (1, 8)
/// cells to the gap (5, 8), then 5 straight: 2 (sqrt(2) + 7) + 10 m, plus the sqrt(2.6) m.
#[test]
fn the_nearest_free_cell_is_searched_on_both_sides() {
    let g = wall_grid();
    let p = [10.6, 1.2, 3.0];
    assert!(!g.line_of_sight(&p, &[21.0, 17.0, 3.0]));
    assert_close(g.path_length(1, &p), 2.0 * 2f64.sqrt() + 24.0 + 2.6f64.sqrt(), "from (4, 0, 1)");
}

/// Equally near free cells: the first in z, then y, then x order (the lower coordinates) is taken,
/// so a result does not depend on anything but the grid. (11, 1, 3), on the wall, is 2 m from both
/// (9, 1, 3) of (4, 0, 1) and (13, 1, 3) of (6, 0, 1), the only free cells that near; from (4, 0)
/// to target 0 (cell (1, 1)) is 2 (sqrt(2) + 2) m, plus the 2 m. From (6, 0) it would be round the
/// wall, 2 (5 sqrt(2) + 10) + 2 m.
#[test]
fn between_equally_near_free_cells_the_lower_one_is_taken() {
    let g = wall_grid();
    let p = [11.0, 1.0, 3.0];
    assert!(!g.line_of_sight(&p, &[3.0, 3.0, 3.0]), "the point is on the wall");
    assert_close(g.path_length(0, &p), 2.0 * 2f64.sqrt() + 6.0, "from (4, 0, 1)");
}

/// The same tie along y: a wall at y = 9 (0.2 m thick) from below the grid to x = 14 blocks row
/// j = 4 for i = 0..=7. (5, 9, 3), on it, is 2 m from (5, 7, 3) of (2, 3, 1) and (5, 11, 3) of
/// (2, 5, 1); the lower, (2, 3, 1), is taken: 4 m straight to target (5, 3, 3), plus the 2 m.
#[test]
fn between_equally_near_free_cells_the_lower_one_in_y_is_taken() {
    let wall = Aabb::new([-1.0, 8.9, -10.0], [14.0, 9.1, 10.0]);
    let g = Guidance::new(area(), &[wall], &[[5.0, 3.0, 3.0]], CELL);
    let p = [5.0, 9.0, 3.0];
    assert!(!g.line_of_sight(&p, &[5.0, 3.0, 3.0]), "the point is on the wall");
    assert_close(g.path_length(0, &p), 6.0, "from (2, 3, 1)");
}

/// And along z: a floor at z = 3 over the whole grid blocks layer 1 and parts the other two. From
/// (5, 3, 3), on it, the cells below and above, (2, 1, 0) and (2, 1, 2), are both 2 m away; the
/// lower is taken, where target (5, 3, 1) sits: 2 m. From the upper one no path would reach it.
#[test]
fn between_equally_near_free_cells_the_lower_one_in_z_is_taken() {
    let floor = Aabb::new([-1.0, -1.0, 2.9], [25.0, 21.0, 3.1]);
    let g = Guidance::new(area(), &[floor], &[[5.0, 3.0, 1.0]], CELL);
    let p = [5.0, 3.0, 3.0];
    assert!(!g.line_of_sight(&p, &[5.0, 3.0, 1.0]), "the point is on the floor");
    assert_close(g.path_length(0, &p), 2.0, "from (2, 1, 0)");
    assert_eq!(g.path_length(0, &[5.0, 3.0, 5.0]), f64::INFINITY, "above the floor");
}

/// A blocked cell in the top layer: a ceiling at z = 5 over the whole grid blocks layer 2. From
/// (5, 3, 5), on it, the nearest free cell is the one right below, (2, 1, 1) at 2 m, not one two
/// layers down; target (5, 3, 3) is its centre: 2 m.
#[test]
fn in_the_top_layer_the_nearest_free_cell_is_the_one_below() {
    let ceiling = Aabb::new([-1.0, -1.0, 4.9], [25.0, 21.0, 5.1]);
    let g = Guidance::new(area(), &[ceiling], &[[5.0, 3.0, 3.0]], CELL);
    let p = [5.0, 3.0, 5.0];
    assert!(!g.line_of_sight(&p, &[5.0, 3.0, 3.0]), "the point is on the ceiling");
    assert_close(g.path_length(0, &p), 2.0, "from (2, 1, 1)");
}

/// A tie in the descent: a wall at x = 11 (0.2 m thick) over y in [7, 15] blocks cells (5, 3..=7),
/// mirror images about row j = 5 (centre y = 11), with gaps (5, 2) and (5, 8) equally far on
/// either side. From (1, 11, 3), the centre of (0, 5, 1), to target (21, 11, 3), the centre of
/// (10, 5, 1), both ways round are 2 (2 (3 sqrt(2) + 2)) m: (5, 3) cells to a gap, then (5, 3) on.
/// The first step of the descent has two neighbours with the least field, (1, 4, 1) and (1, 6, 1),
/// equal to the bit (mirrored paths add the same f32 lengths in the same order), and the lower
/// one in y, first in neighbour order, is taken. The descent then runs (2, 3), (3, 2), (4, 2),
/// (5, 2) (each the least field; every straight or off-path step lowers the field by less), and
/// its next cell (6, 3), centre (13, 7), is behind the wall (the sight line is at y = 7.7 at
/// x = 10.9), so the carrot is the gap cell's centre (11, 5, 3), below row 5, not its mirror
/// (11, 17, 3). Pins the neighbour order on ties, as the free-cell tie tests pin theirs.
#[test]
fn between_equally_short_ways_round_the_descent_takes_the_lower_one_in_y() {
    let wall = Aabb::new([10.9, 7.0, -10.0], [11.1, 15.0, 10.0]);
    let g = Guidance::new(area(), &[wall], &[[21.0, 11.0, 3.0]], CELL);
    let p = [1.0, 11.0, 3.0];
    assert!(!g.line_of_sight(&p, &[21.0, 11.0, 3.0]), "the wall is in the way");
    assert_close(g.path_length(0, &p), 4.0 * (3.0 * 2f64.sqrt() + 2.0), "either way round");
    let carrot = g.target_point(0, &p);
    assert_eq!(carrot, [11.0, 5.0, 3.0], "the lower gap");
    assert!(g.line_of_sight(&p, &carrot));
}
