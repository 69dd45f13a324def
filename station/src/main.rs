//! `sar_station`: the ground station (see the crate documentation).

fn main() -> std::process::ExitCode {
    // rerun's usage reports are compiled out of its SDK here (its `analytics` feature is off); this
    // variable would still start the pipeline its login code links, so it never reaches it. Before
    // any thread exists.
    std::env::remove_var("FORCE_RERUN_ANALYTICS");
    runtime::cli::run_main("station", station::process::run)
}
