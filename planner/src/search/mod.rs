//! Search planning (P2): formulations, linearised objective, guidance and the MPC loop.
pub mod epigraph;
pub mod formulation;
pub mod guidance;
mod incumbent;
pub mod mpc;
mod p2_options;
pub mod polish;
pub mod separation;
pub mod sweep;
pub mod tour;
pub mod unreachable;

pub use formulation::{Formulation, P2Model, P2Options, P2OptionsError, P2Problem};
pub use mpc::{Mpc, MpcSettings, Plan, PlanSource};
pub use tour::VisitOrder;
pub use unreachable::Unreachable;
