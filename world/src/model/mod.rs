//! Solver-independent world and agent models.
pub mod camera;
pub mod cuboids;
pub mod dynamics;
pub mod geometry;
