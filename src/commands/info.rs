//! `diffusor info`: what a scene contains, without solving it.

use clap::Args;
use diffusor::color::REC709_LUMINANCE;
use diffusor::scene::{LUMENS_PER_WATT, MeshingMode, Output, Units};
use diffusor::{Error, mesh::Mesh, scene::Scene};
use std::f64::consts::PI;
use std::path::PathBuf;

/// Arguments of `diffusor info`.
#[derive(Args)]
pub struct InfoArgs {
    /// Scene file (.ron), or a bare model: .obj, .gltf or .glb.
    pub scene: PathBuf,
    #[command(flatten)]
    pub mesh: super::MeshArgs,
    /// Describe the scene with the built-in mesh, solver and shading
    /// settings instead of the file's (what the solving commands'
    /// `--solver-defaults` runs), then the mesh flags given here.
    #[arg(long)]
    pub solver_defaults: bool,
    /// List every object (by default the first 20) and every warning (by
    /// default summarised by kind).
    #[arg(short, long)]
    pub verbose: bool,
    /// Refuse what a forgiving OBJ/glTF import would assume: its first
    /// warning becomes the error.
    #[arg(long)]
    pub strict: bool,
}

/// Objects listed without --verbose.
const LISTED: usize = 20;

/// Runs `diffusor info`: prints to stdout, so it can be piped.
pub fn run(args: InfoArgs) -> Result<(), Error> {
    let overrides = diffusor::scene::Overrides {
        solver_defaults: args.solver_defaults,
        ..args.mesh.overrides()
    };
    let scene = Scene::load_with(&args.scene, &overrides)?;
    let verbosity = if args.verbose {
        super::progress::Verbosity::Verbose
    } else {
        super::progress::Verbosity::Normal
    };
    super::check_import(&scene, args.strict, verbosity)?;
    let mesh = Mesh::build(&scene, scene.element_size).map_err(|e| e.in_file(&scene.source))?;
    print!("{}", describe(&scene, &mesh, args.verbose));
    // What the scene leaves unset an export chooses for itself.
    let exported = Scene::load_with(
        &args.scene,
        &diffusor::scene::Overrides {
            output: Output::Vertices,
            ..overrides
        },
    )?;
    let (e, v) = (&exported.solver, &scene.solver);
    if (e.shooter_cells, e.full_cells_share) != (v.shooter_cells, v.full_cells_share) {
        println!(
            "export:   `solve --export` shows the vertices' values: shooter_cells {}, full_cells_share {} (left to the output by the scene)",
            e.shooter_cells, e.full_cells_share
        );
    }
    Ok(())
}

/// The report `info` prints.
fn describe(scene: &Scene, mesh: &Mesh, all: bool) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let (lo, hi) = scene.bounds();
    let faces: usize = scene.objects.iter().map(|o| o.faces.len()).sum();
    let _ = writeln!(s, "scene:    {}", scene.source.display());
    let _ = writeln!(
        s,
        "objects:  {} ({} faces, {} materials)",
        scene.objects.len(),
        faces,
        scene.materials.len()
    );
    // Patches per object, and which objects emit.
    let mut patches = vec![0usize; scene.objects.len()];
    let mut emitting = vec![false; scene.objects.len()];
    let mut power = [0f64; 3];
    let mut emitters = 0;
    for p in &mesh.patches {
        patches[p.object as usize] += 1;
        if p.emission.max_element() > 0.0 {
            emitters += 1;
            emitting[p.object as usize] = true;
            for (c, w) in power.iter_mut().enumerate() {
                *w += PI * p.emission[c] as f64 * p.area as f64;
            }
        }
    }
    for (i, o) in scene.objects.iter().enumerate() {
        if i == LISTED && !all {
            let _ = writeln!(
                s,
                "  … and {} more (--verbose lists all)",
                scene.objects.len() - LISTED
            );
            break;
        }
        let _ = writeln!(
            s,
            "  {:<24} {} faces, {} patches{}",
            o.name,
            o.faces.len(),
            patches[i],
            if emitting[i] { ", emits" } else { "" }
        );
    }
    let _ = writeln!(
        s,
        "patches:  {} ({} input faces skipped)",
        mesh.patches.len(),
        mesh.skipped_faces
    );
    let _ = writeln!(
        s,
        "elements: {} (element size {} m), {} vertices",
        mesh.elements.len(),
        mesh.element_size,
        mesh.vertices.len()
    );
    let m = &scene.meshing;
    let adaptive = format!(
        "adaptive from the elements above: tolerance {}, smallest element {} m, at most {} elements",
        m.tolerance,
        m.min_element_size,
        m.element_limit(mesh.elements.len())
    );
    let _ = match (m.named, m.mode) {
        (true, MeshingMode::Uniform) => writeln!(s, "meshing:  uniform"),
        (true, MeshingMode::Adaptive) => writeln!(s, "meshing:  {adaptive}"),
        // Unnamed, the mode is each output's (`Output::meshing`): say both.
        (false, mode) => writeln!(
            s,
            "meshing:  by output: {} for `render`; {} for `probe`; uniform for `grid`; {adaptive} for `solve --export`",
            mode_name(mode),
            mode_name(Output::Points.meshing(&scene.shading)),
        ),
    };
    let names: Vec<&str> = scene
        .objects
        .iter()
        .zip(&emitting)
        .filter(|(_, e)| **e)
        .map(|(o, _)| o.name.as_str())
        .collect();
    let _ = writeln!(
        s,
        "emitters: {} patches in {} objects{}{}",
        emitters,
        names.len(),
        if names.is_empty() { "" } else { ": " },
        names.join(", ")
    );
    let _ = writeln!(
        s,
        "emitted power: {:.6} {:.6} {:.6} W (r g b; Σ π·Le·A)",
        power[0], power[1], power[2]
    );
    if scene.units == Units::Photometric {
        let lm = LUMENS_PER_WATT as f64
            * (0..3)
                .map(|c| power[c] * REC709_LUMINANCE[c] as f64)
                .sum::<f64>();
        let _ = writeln!(
            s,
            "units:    Photometric (emission read in cd/m², intensity in cd, ÷ 683 per channel); luminous flux of the surfaces {lm:.3} lm (683 × Y of the power above)"
        );
    }
    let _ = writeln!(
        s,
        "bounding box: ({}, {}, {}) to ({}, {}, {}) m, diagonal {} m",
        lo.x,
        lo.y,
        lo.z,
        hi.x,
        hi.y,
        hi.z,
        (hi - lo).length()
    );
    let c = &scene.camera;
    let _ = writeln!(
        s,
        "camera:   {} × {} px, fov {}°, eye ({}, {}, {})",
        c.width, c.height, c.fov_y_degrees, c.eye.x, c.eye.y, c.eye.z
    );
    let v = &scene.solver;
    let cells = if v.full_cells_share > 0.0 {
        format!(
            "{} (fewer for reflector shots below {} of the emitted power)",
            v.shooter_cells, v.full_cells_share
        )
    } else {
        format!("{} (every shot)", v.shooter_cells)
    };
    let _ = writeln!(
        s,
        "solver:   residual {}, max_shots {}, shooter_cells {cells}, far_field {:?}, source_radiosity {:?}, fill_hidden {}, ambient {}, seed {}",
        v.residual, v.max_shots, v.far_field, v.source_radiosity, v.fill_hidden, v.ambient, v.seed
    );
    let _ = writeln!(
        s,
        "shading:  view {:?}, points {:?}",
        scene.shading.view, scene.shading.points
    );
    let _ = writeln!(
        s,
        "warnings: {} (import), {} (mesh)",
        scene.warnings.len(),
        mesh.warnings.len()
    );
    for w in super::mesh_warning_lines(&mesh.warnings, all) {
        let _ = writeln!(s, "  {w}");
    }
    for g in &scene.grids {
        let _ = match diffusor::grid::layout(g) {
            Ok(l) => writeln!(
                s,
                "grid '{}': {}; {} × {} cells of {:.4} × {:.4} m (spacing ≤ {:.4} m, {}), {} points",
                l.name,
                l.description,
                l.cells[0],
                l.cells[1],
                l.cell_m[0],
                l.cell_m[1],
                l.max_spacing_m,
                l.spacing_rule,
                l.points.len()
            ),
            Err(e) => writeln!(s, "{e}"),
        };
    }
    if let Some(sky) = &scene.sky {
        let side = diffusor::form_factor::sky::strata_side(v.sky_rays);
        let _ = writeln!(
            s,
            "sky:      {} W·sr⁻¹·m⁻², {} rays per vertex",
            sky.describe(),
            side * side
        );
    }
    if !scene.point_lights.is_empty() || !scene.punctual_lights.is_empty() {
        let _ = writeln!(
            s,
            "point/spot lights: {} lit ({} glTF punctual lights read)",
            scene.point_lights.len(),
            scene.punctual_lights.len()
        );
    }
    for l in &scene.point_lights {
        if let Some(m) = &l.luminaire {
            let stated = m
                .photometry
                .stated_lumens
                .map_or("absolute photometry".to_owned(), |lm| {
                    format!("lamps {lm:.1} lm")
                });
            let _ = writeln!(
                s,
                "  {}: {} ({stated}, web {:.1} lm; × {} = {:.1} lm emitted by a white light)",
                l.name,
                m.file.display(),
                m.photometry.web.flux(),
                m.candela_scale,
                m.lumens()
            );
        }
    }
    if scene.light_groups.len() > 1 {
        let _ = writeln!(
            s,
            "light groups: {} (each solved alone; --mix GROUP=W,... on render, probe and grid)",
            scene.light_groups.listed()
        );
    }
    s
}

/// A meshing mode as `info` names it.
fn mode_name(mode: MeshingMode) -> &'static str {
    match mode {
        MeshingMode::Uniform => "uniform",
        MeshingMode::Adaptive => "adaptive",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn counts_and_emitted_power_of_a_small_scene() {
        let text = r#"(
            materials: {
                "grey": (reflectance: (0.5, 0.5, 0.5)),
                "lamp": (reflectance: (0.5, 0.5, 0.5), emission: (2, 1, 0)),
            },
            objects: [
                (name: "floor", material: "grey", shape: Quad([(0,0,0), (2,0,0), (2,0,-1), (0,0,-1)])),
                (name: "light", material: "lamp", shape: Quad([(0,1,0), (0,1,-1), (1,1,-1), (1,1,0)])),
            ],
            mesh: (element_size: 0.5),
        )"#;
        let desc = diffusor::scene::parse_ron(text, Path::new("t.ron")).unwrap();
        let scene = Scene::from_desc(desc, Path::new("t.ron"), Path::new(".")).unwrap();
        let mesh = Mesh::build(&scene, scene.element_size).unwrap();
        let out = describe(&scene, &mesh, false);
        assert!(out.contains("objects:  2 (2 faces, 2 materials)"), "{out}");
        assert!(out.contains("patches:  2 "), "{out}");
        // 2 m × 1 m at 0.5 m is 4 × 2 elements; 1 m² is 2 × 2.
        assert!(out.contains("elements: 12 "), "{out}");
        assert!(
            out.contains("emitters: 1 patches in 1 objects: light"),
            "{out}"
        );
        // π · (2, 1, 0) W·sr⁻¹·m⁻² · 1 m².
        assert!(
            out.contains("emitted power: 6.283185 3.141593 0.000000 W"),
            "{out}"
        );
        assert!(out.contains("(0, 0, -1) to (2, 1, 0) m"), "{out}");
    }

    /// A photometric scene says so and gives its surfaces' luminous flux:
    /// 683 cd/m² white over 1 m² is 1 W·sr⁻¹·m⁻² per channel, π W per
    /// channel, 683·π = 2145.708 lm (Y of white is 1). A radiometric scene's
    /// output has no `units:` line (it stays as it was).
    #[test]
    fn a_photometric_scene_states_its_units_and_flux() {
        let text = |units: &str| {
            format!(
                r#"(
                units: {units},
                materials: {{ "lamp": (reflectance: (0.5, 0.5, 0.5), emission: (683, 683, 683)) }},
                objects: [
                    (name: "light", material: "lamp", shape: Quad([(0,1,0), (0,1,-1), (1,1,-1), (1,1,0)])),
                ],
            )"#
            )
        };
        let describe_units = |units: &str| {
            let desc = diffusor::scene::parse_ron(&text(units), Path::new("t.ron")).unwrap();
            let scene = Scene::from_desc(desc, Path::new("t.ron"), Path::new(".")).unwrap();
            let mesh = Mesh::build(&scene, scene.element_size).unwrap();
            describe(&scene, &mesh, false)
        };
        let out = describe_units("Photometric");
        assert!(out.contains("units:    Photometric"), "{out}");
        let lm: f64 = out
            .split("luminous flux of the surfaces ")
            .nth(1)
            .and_then(|rest| rest.split(' ').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{out}"));
        let want = 683.0 * std::f64::consts::PI;
        assert!(((lm - want) / want).abs() < 1e-5, "{lm} lm vs {want}");
        assert!(!describe_units("Radiometric").contains("units:"));
    }
}
