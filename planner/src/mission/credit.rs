//! How a cuboid earns `V(n) = 1`.
//!
//! The paper credits a cuboid when the agent's position lies inside it (Sec. VI-B, `V(n)`); a
//! `guaranteed` cuboid is small enough that this means its cell is imaged, a `paper` cuboid is
//! not. [`Credit::Footprint`] credits the cell itself: `V(n) = 1` once the camera has imaged every
//! imageable point of cuboid `n`'s cell, with the same rule as the summary's camera coverage
//! ([`world::imaging`]: the measured path sampled at 10 Hz between states, gimbal on the face
//! whose zone holds the camera, footprint `r(delta)`, line of sight checked). A sweep past
//! neighbouring cells credits them; a cell partly imaged from inside its cuboid is not credited.

use serde::{Deserialize, Serialize};

use world::coverage::{CoverageSettings, FaceGrid};
use world::imaging::{cell_done, Imaging};
use world::model::cuboids::SearchCuboid;
use world::model::geometry::Vec3;
use world::scenario::Scenario;

/// What earns a cuboid its `V(n) = 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Credit {
    /// A measured position inside the cuboid (the paper's `V(n)`).
    Cuboid,
    /// Every imageable point of the cuboid's cell imaged by the camera along the measured path.
    Footprint,
}

/// The camera's record along the measured path, for [`Credit::Footprint`].
#[derive(Clone, Debug)]
pub(crate) struct CameraCredit {
    imaging: Imaging,
    dt: f64,
    /// The previous measured position: the segment from it to the next one is imaged.
    last: Option<Vec3>,
}

impl CameraCredit {
    /// The searched faces of `scn` (the planner's map), nothing imaged yet.
    pub fn new(scn: &Scenario) -> Self {
        Self { imaging: Imaging::new(scn, &CoverageSettings::default()), dt: scn.agent.dt, last: None }
    }

    /// The faces of a new map, keeping what was imaged of the faces both maps know.
    pub(crate) fn on_new_map(&mut self, scn: &Scenario) {
        let mut next = Imaging::new(scn, &CoverageSettings::default());
        next.inherit(&self.imaging);
        self.imaging = next;
    }

    /// The next measured position: images the step's segment from the previous one (a single
    /// sample for the first). `margin_m` bounds the estimate's error (0 on an exact state); see
    /// [`Imaging::image`].
    pub(crate) fn observe(&mut self, p: &Vec3, margin_m: f64) {
        match self.last {
            Some(from) => self.imaging.image_segment(&from, p, self.dt, margin_m),
            None => self.imaging.image(p, margin_m),
        }
        self.last = Some(*p);
    }

    /// Whether the cell of `c` is imaged (its imageable points all).
    pub fn credits(&mut self, c: &SearchCuboid) -> bool {
        self.imaging.cell_imaged(c.face, &c.cell)
    }
}

/// `V(n)` on the ground truth for the summary: with [`Credit::Footprint`], the cells that the
/// camera coverage's `grids` show imaged (occluded points aside); with [`Credit::Cuboid`], the
/// cuboids containing a flown search position (`inside`, computed by the caller).
pub(crate) fn credited_on(credit: Credit, cuboids: &[SearchCuboid], grids: &[FaceGrid], inside: Vec<bool>) -> Vec<bool> {
    match credit {
        Credit::Cuboid => inside,
        Credit::Footprint => cuboids.iter().map(|c| cell_done(grids, c.face, &c.cell)).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::visits::Visits;
    use world::model::cuboids::scenario_cuboids;
    use world::scenario::CuboidMode;

    fn fig5() -> Scenario {
        Scenario::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper-fig5.toml"))).expect("fig5")
    }

    /// States along the -x face's lower row (plane x = 225) at depth 28 and height `z`, 15 m apart.
    fn row(z: f64) -> Vec<Vec3> {
        (0..6).map(|i| [197.0, 245.0 - 15.0 * i as f64, z]).collect()
    }

    #[test]
    fn a_sweep_credits_the_cells_it_imaged_whole_where_the_paper_credits_none() {
        let scn = fig5();
        let cuboids = scenario_cuboids(&scn, CuboidMode::Guaranteed);
        // No state lands in a 1.18 m guaranteed cuboid (y = 245, 230, ..., 170; the cells'
        // centres are y = 225 and 195): the paper's V(n) credits nothing.
        let mut paper = Visits::default();
        paper.replace(cuboids.clone(), &[]);
        assert_eq!(row(15.0).iter().map(|p| paper.observe(p, 0.0)).sum::<usize>(), 0);
        // The camera swept both lower cells of the -x face whole (footprint 32.3 m at 28 m, the
        // height within 1.17 m of the row's centre): exactly those two are credited.
        let mut camera = CameraCredit::new(&scn);
        let mut visits = Visits::default();
        visits.replace(cuboids.clone(), &[]);
        let credited: usize = row(15.0)
            .iter()
            .map(|p| {
                camera.observe(p, 0.0);
                visits.observe_camera(&mut camera)
            })
            .sum();
        assert_eq!(credited, 2);
        for (c, v) in cuboids.iter().zip(visits.flags()) {
            assert_eq!(*v, c.face == world::scenario::Face::MinusX && c.cell.max[2] <= 30.0, "{:?}", c.cell);
        }
        // The same sweep 1.5 m too low leaves the top strip of both cells unimaged: none credited.
        let mut camera = CameraCredit::new(&scn);
        let mut low = Visits::default();
        low.replace(cuboids, &[]);
        let credited: usize = row(13.5)
            .iter()
            .map(|p| {
                camera.observe(p, 0.0);
                low.observe_camera(&mut camera)
            })
            .sum();
        assert_eq!(credited, 0);
    }
}
