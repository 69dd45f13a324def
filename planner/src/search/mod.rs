//! Search planning (P2): formulations, linearised objective, guidance and the MPC loop.
mod box_faces;
pub mod epigraph;
pub mod formulation;
pub mod guidance;
mod incumbent;
pub mod mpc;
mod p2_options;
pub mod polish;
mod problem;
pub mod separation;
pub mod sweep;
pub mod tour;
pub mod unreachable;

pub use formulation::P2Model;
pub use mpc::{Mpc, MpcSettings, Plan, PlanSource};
pub use p2_options::{Formulation, P2Options, P2OptionsError};
pub use problem::P2Problem;
pub use tour::VisitOrder;
pub use unreachable::Unreachable;
