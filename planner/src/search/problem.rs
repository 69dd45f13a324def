//! What one (P2) solve depends on, apart from how it is encoded (the options) and the solver.

use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::{Aabb, Vec3};

/// Everything one P2 solve depends on.
#[derive(Clone, Debug)]
pub struct P2Problem<'a> {
    pub model: &'a AgentModel,
    /// `x_{t|t}` (P2_8): the measured state.
    pub x0: AgentState,
    pub horizon: usize,
    /// Search cuboids `C_n`.
    pub cuboids: &'a [Aabb],
    /// `V(n)`.
    pub visited: &'a [bool],
    /// Boxes to avoid, already grown by the safety margin.
    pub keep_out: &'a [Aabb],
    /// Surveillance bounds (ground `z >= 0` at least; other sides may be infinite).
    pub bounds: Aabb,
    /// The distance target `x*` of (mission_objective).
    pub target: Vec3,
    /// `(a, b, c)`.
    pub weights: [f64; 3],
    /// Objective of a plan known to be feasible (the warm start), if any.
    pub incumbent: Option<f64>,
}
