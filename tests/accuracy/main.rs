//! Accuracy against closed forms and physical truths: analytic form factors
//! and identities, the furnace, final gather, the Cornell box, sharp shadows,
//! adaptive meshing, the metering baselines and the CIE 171:2006 cases. One test binary (issue 13):
//! each integration-test file used to be its own binary, each linking the
//! whole library.

#[path = "../support/mod.rs"]
mod support;

mod adaptive_meshing;
mod analytic;
mod bare_obj_room;
mod cie171;
mod cornell_box;
mod default_pipeline;
mod final_gather;
mod form_factors;
mod furnace;
mod grids;
mod light_groups;
mod lights;
mod luminaires;
mod metering;
mod metering_baselines;
mod pixel_direct;
mod pixel_gather;
mod sharp_shadow;
mod sky;
mod two_sided;
