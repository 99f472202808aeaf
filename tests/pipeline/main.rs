//! The pipeline as a whole: bit-identical results whatever the thread count,
//! exports and saved solutions, and the modules' layering. One test binary
//! (issue 13): each integration-test file used to be its own binary, each
//! linking the whole library.

#[path = "../support/mod.rs"]
mod support;

mod determinism;
mod enclosure_culling;
mod export;
mod false_color;
mod layering;
mod light_groups;
mod reference_images;
mod thread_count;
