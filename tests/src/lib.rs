//! Multi-process integration tests of the pipeline (real processes, real iceoryx2 shared memory)
//! live here once the pipeline exists. The single-process planner tests are in `planner/tests/`.
