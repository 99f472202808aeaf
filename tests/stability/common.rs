//! Closed forms and helpers shared by the catalogue.
#![allow(dead_code)]

use crate::support;
use diffusor::mesh::Mesh;
use diffusor::ray_caster::RayCaster;
use diffusor::scene::Scene;
use diffusor::solve::{ProgressiveSolver, Solution};
use std::f64::consts::PI;
use std::path::Path;

/// Le that makes a source's radiosity πLe = 1 W·m⁻²: then a black receiver's
/// irradiance after one shot is its form factor to the source.
pub const UNIT_RADIOSITY_LE: &str = "0.3183098862";

/// Text of a scene file under scenes/stability/.
pub fn scene_text(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/stability")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Path of a file under scenes/stability/.
pub fn stability_path(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/stability")
        .join(name)
}

/// Meshes and solves a scene with its own settings.
pub fn solve(scene: &Scene) -> (Mesh, RayCaster, Solution) {
    let (mesh, caster) = support::prepare(scene);
    let solution = ProgressiveSolver::new(&mesh, &caster, &scene.solver)
        .unwrap()
        .run(|_| true);
    (mesh, caster, solution)
}

/// Perpendicular rectangles sharing an edge of length x; i has width y, j width z.
/// F_ij (docs/radiosity-notes.md).
pub fn perpendicular_shared_edge(x: f64, y: f64, z: f64) -> f64 {
    let (w, h) = (y / x, z / x);
    let (w2, h2) = (w * w, h * h);
    let s = (h2 + w2).sqrt();
    let log = ((1.0 + w2) * (1.0 + h2) / (1.0 + w2 + h2)).ln()
        + w2 * (w2 * (1.0 + w2 + h2) / ((1.0 + w2) * (w2 + h2))).ln()
        + h2 * (h2 * (1.0 + h2 + w2) / ((1.0 + h2) * (h2 + w2))).ln();
    1.0 / (PI * w)
        * (w * (1.0 / w).atan() + h * (1.0 / h).atan() - s * (1.0 / s).atan() + 0.25 * log)
}

/// Differential area under one corner of a parallel a × b rectangle at distance c.
pub fn under_corner(a: f64, b: f64, c: f64) -> f64 {
    let (a, b) = (a / c, b / c);
    let (ra, rb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
    1.0 / (2.0 * PI) * (a / ra * (b / ra).atan() + b / rb * (a / rb).atan())
}

/// Differential area at (x, y) in a plane parallel to the rectangle
/// [x0, x1] × [y0, y1] at distance c (signed superposition of corner rectangles;
/// any position, inside or outside the rectangle's shadow).
pub fn under_rectangle(x: f64, y: f64, x0: f64, x1: f64, y0: f64, y1: f64, c: f64) -> f64 {
    // F of the rectangle [x, u] × [y, v] with a corner over the point, signed.
    let corner = |u: f64, v: f64| {
        let (du, dv) = (u - x, v - y);
        if du == 0.0 || dv == 0.0 {
            return 0.0;
        }
        du.signum() * dv.signum() * under_corner(du.abs(), dv.abs(), c)
    };
    corner(x1, y1) - corner(x0, y1) - corner(x1, y0) + corner(x0, y0)
}

/// Relative difference, signed.
pub fn rel(got: f64, expected: f64) -> f64 {
    (got - expected) / expected
}
