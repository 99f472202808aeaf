//! # diffusor
//!
//! A progressive radiosity solver with incident light metering.
//!
//! The data flow, one module per step (ARCHITECTURE.md draws it):
//! [`scene`] (RON + OBJ/MTL + command-line overrides → checked [`scene::Scene`]) →
//! [`mesh`] (patches that shoot, elements that receive) →
//! [`ray_caster`] (BVH) → [`form_factor`] + [`solve`] (progressive refinement) →
//! [`refine`] (adaptive meshing) → [`final_gather`] (optional) →
//! [`meter`] (white diffusors, m = π / median E) → [`view`] (rasterized) +
//! [`display_mapping`] (metered, sRGB) → files ([`view`], [`export`],
//! [`solution_file`], [`report`]); [`pipeline`] drives the stages. The oracles
//! ([`reference`], [`analytic`]) and tools ([`probe`], [`grid`], [`error_metrics`],
//! [`chart`]) sit above them; no stage imports them.
//!
//! Units: radiance L and emitted radiance Le in W·sr⁻¹·m⁻² per RGB channel;
//! irradiance E and radiosity B = πL in W·m⁻²; reflectance in [0, 1); metres;
//! right-handed, y up.
//!
//! ```no_run
//! use diffusor::{pipeline, scene::Scene};
//! let scene = Scene::load("scenes/cornell-box.ron".as_ref())?;
//! let rendered = pipeline::render(&scene, |_| true)?;
//! diffusor::view::write_png("cornell.png".as_ref(), &rendered.image, &rendered.mapping)?;
//! # Ok::<(), diffusor::Error>(())
//! ```

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod analytic;
pub mod camera;
pub mod camera_path;
pub mod chart;
pub mod color;
pub mod csv_columns;
pub mod display_mapping;
pub mod error;
pub mod error_metrics;
pub mod export;
pub mod false_color;
pub mod final_gather;
pub mod form_factor;
pub mod grid;
pub mod lambert;
pub mod mesh;
pub mod meter;
pub mod output_file;
pub mod pipeline;
pub mod probe;
pub mod random;
pub mod ray_caster;
pub mod reference;
pub mod refine;
pub mod report;
pub mod sampling;
pub mod scene;
pub mod solution_file;
pub mod solve;
pub mod units;
pub mod view;

pub use error::{Error, Result};
