//! The stability catalogue (issue 4): hard scenes where radiosity methods are
//! known to fail, each with a test that pins down what diffusor does. Every test
//! prints its measured number; docs/stability.md collects them.

#[path = "../support/mod.rs"]
mod support;

mod common;

mod bright;
mod degenerate;
mod emitters;
mod leaks;
mod metering;
mod normals;
mod numbers;
mod overlap;
mod scale;
mod shadows;
mod touching;
