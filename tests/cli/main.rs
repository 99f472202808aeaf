//! The binary and what it reads: command-line output and exit codes, Ctrl-C,
//! `diffusor probe`, broken and fuzzed inputs, real-world OBJ files and the
//! documented scene format. One test binary (issue 13): each integration-test
//! file used to be its own binary, each linking the whole library.

#[path = "../support/mod.rs"]
mod support;

mod broken_inputs;
mod camera_path_cli;
mod cli_interrupt;
mod cli_output;
mod false_color_cli;
mod fuzz_regressions;
mod gltf_input;
mod grid_cli;
mod light_groups_cli;
mod metering_flags;
mod obj_input;
mod photometric_units;
mod pixel_direct_cli;
mod pixel_gather_cli;
mod pixel_view_cli;
mod probe_cli;
mod scene_format_doc;
mod sky_cli;
mod solver_flags;
