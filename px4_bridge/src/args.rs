//! Command-line flags: the typed struct lives in the runtime crate, so the launcher that starts
//! the bridge writes the same flags the bridge parses.

pub use runtime::cli::BridgeArgs as Args;
