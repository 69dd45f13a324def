//! Command-line flags: the typed struct lives in the runtime crate, so the launcher that starts
//! the mock writes the same flags the mock parses.

pub use runtime::cli::MockPx4Args as Args;
