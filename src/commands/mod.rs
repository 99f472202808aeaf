//! Arguments and loading shared by the subcommands.

pub mod chart;
pub mod grid;
pub mod info;
pub mod interrupt;
pub mod probe;
pub mod progress;
pub mod render;
pub mod solve;

use clap::Args;
use diffusor::{
    Error,
    mesh::Mesh,
    meter::Metering,
    refine::RefinementStats,
    scene::{EstimatorKind, MeshingMode, Overrides, Scene, SourceRadiosity},
    solve::SolveStats,
};
use std::path::PathBuf;

/// The mesh flags, shared by every command that meshes; they override the
/// scene file's `mesh` settings.
#[derive(Args)]
pub struct MeshArgs {
    /// Target element edge length, metres: the uniform size, or the adaptive
    /// starting size (overrides mesh.element_size).
    #[arg(long, value_name = "METRES")]
    pub element_size: Option<f32>,
    /// Uniform elements, or elements refined where the light changes (overrides
    /// mesh.meshing).
    #[arg(long, value_enum)]
    pub meshing: Option<MeshingMode>,
    /// Adaptive split tolerance: largest interpolation error of reflected light
    /// allowed in an element, as a fraction of the scene's mean irradiance
    /// (overrides mesh.tolerance).
    #[arg(long, value_name = "FRACTION")]
    pub mesh_tolerance: Option<f32>,
    /// Adaptive: smallest element edge, metres (overrides mesh.min_element_size).
    #[arg(long, value_name = "METRES")]
    pub min_element_size: Option<f32>,
    /// Adaptive: element count refinement stays under (overrides mesh.max_elements).
    #[arg(long)]
    pub max_elements: Option<usize>,
}

impl MeshArgs {
    /// The flags as overrides of the scene file.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            element_size: self.element_size,
            meshing: self.meshing,
            mesh_tolerance: self.mesh_tolerance,
            min_element_size: self.min_element_size,
            max_elements: self.max_elements,
            ..Overrides::default()
        }
    }
}

/// Settings shared by every command that solves; they override the scene file.
#[derive(Args)]
pub struct SolveArgs {
    /// Scene file (.ron), or a bare model: .obj, .gltf or .glb.
    pub scene: PathBuf,
    /// Seed of the sample jitter (overrides solver.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Ignore the scene file's mesh, solver and shading sections: the
    /// built-in defaults, then the flags given here.
    #[arg(long)]
    pub solver_defaults: bool,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub mesh: MeshArgs,
    /// Stop when unshot power / emitted power is below this (overrides solver.residual).
    #[arg(long)]
    pub residual: Option<f64>,
    /// Shot limit (overrides solver.max_shots).
    #[arg(long)]
    pub max_shots: Option<usize>,
    /// Form-factor estimator (overrides solver.estimator).
    #[arg(long, value_enum)]
    pub estimator: Option<EstimatorKind>,
    /// Rays per shot of the shooting estimator (overrides solver.shooting_rays).
    #[arg(long)]
    pub shooting_rays: Option<usize>,
    /// Reflector shots cast shadow rays only from every N-th base-grid node
    /// and reuse them between where the nodes agree (overrides
    /// solver.visibility_stride; 1: every vertex casts its own).
    #[arg(long, value_name = "N")]
    pub visibility_stride: Option<u32>,
    /// Rays per vertex for the sky's light: more for a smoother sky (or a
    /// bare model's white-sky bake), its noise falling as N^(−3/4) (overrides
    /// solver.sky_rays).
    #[arg(long, value_name = "N")]
    pub sky_rays: Option<usize>,
    /// Source cells per shooter piece (overrides solver.shooter_cells).
    #[arg(long, value_name = "N")]
    pub shooter_cells: Option<usize>,
    /// A reflector shot carrying less than this share of the emitted power
    /// casts fewer source cells, in proportion to the root of its power (at
    /// least 4); 0, the default: every shot casts them all (overrides
    /// solver.full_cells_share).
    #[arg(long, value_name = "SHARE")]
    pub full_cells_share: Option<f64>,
    /// The unshot radiosity a shot's source samples carry: interpolated,
    /// projected or patch-average (overrides solver.source_radiosity).
    #[arg(long, value_enum, value_name = "RULE")]
    pub source_radiosity: Option<SourceRadiosity>,
    /// Receivers a surface covers from every side take their visible
    /// neighbours' mean (overrides solver.fill_hidden; `--fill-hidden=false`
    /// turns off a scene's).
    #[arg(long, value_name = "BOOL", num_args = 0..=1, require_equals = true,
          default_missing_value = "true")]
    pub fill_hidden: Option<bool>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
    /// Print more: a line per decade of unshot power, the energy bookkeeping,
    /// every warning on its own line (by default they are summarised by kind).
    #[arg(short, long, conflicts_with = "quiet")]
    pub verbose: bool,
    /// Refuse what a forgiving OBJ/glTF import would assume (a default
    /// material, a clamped reflectance, Latin-1 text, ...): its first warning
    /// becomes the error.
    #[arg(long)]
    pub strict: bool,
}

impl SolveArgs {
    /// How much to print, from -q and -v.
    pub fn verbosity(&self) -> progress::Verbosity {
        match (self.quiet, self.verbose) {
            (true, _) => progress::Verbosity::Quiet,
            (false, true) => progress::Verbosity::Verbose,
            (false, false) => progress::Verbosity::Normal,
        }
    }

    /// The mesh and solver flags as overrides of the scene file.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            solver_defaults: self.solver_defaults,
            seed: self.seed,
            residual: self.residual,
            max_shots: self.max_shots,
            estimator: self.estimator,
            shooting_rays: self.shooting_rays,
            visibility_stride: self.visibility_stride,
            sky_rays: self.sky_rays,
            shooter_cells: self.shooter_cells,
            full_cells_share: self.full_cells_share,
            source_radiosity: self.source_radiosity,
            fill_hidden: self.fill_hidden,
            ..self.mesh.overrides()
        }
    }
}

/// The light-scene flag of the commands that read a solution (`render`,
/// `probe`, `grid`).
#[derive(Args)]
pub struct MixArgs {
    /// A light scene: each light group's weight, GROUP=W,GROUP=W (e.g.
    /// desk=0.5,ceiling=1), from the groups' solutions without solving again;
    /// groups not named are off (0). Without it every group is on at 1.
    /// Groups are the scene's `group` and `sky_group` (lights without one are
    /// in `default`).
    #[arg(long, value_name = "GROUP=W,...")]
    pub mix: Option<String>,
}

impl MixArgs {
    /// The mix asked for, checked against the scene's groups before anything
    /// is solved.
    pub fn checked(&self, scene: &Scene) -> Result<Option<diffusor::scene::Mix>, Error> {
        let Some(text) = &self.mix else {
            return Ok(None);
        };
        let mix = diffusor::scene::Mix::parse(text, "--mix")?;
        mix.per_group(&scene.light_groups.names, "--mix")?;
        Ok(Some(mix))
    }
}

/// `solved` as the light scene `mix` has it (unchanged without one), and
/// the line that says so.
pub fn mixed(
    solved: diffusor::pipeline::Solved,
    mix: Option<&diffusor::scene::Mix>,
) -> Result<(diffusor::pipeline::Solved, Option<String>), Error> {
    match mix {
        None => Ok((solved, None)),
        Some(mix) => {
            let line = format!(
                "light scene (--mix): {}",
                mix.describe(&solved.mesh.light_groups.names)
            );
            Ok((solved.mixed(mix, "--mix")?, Some(line)))
        }
    }
}

/// The view's flags, for every command whose output depends on the camera
/// (the image, the automatic diffusors); they override the scene file's
/// `camera` (or, without one, the framing camera).
#[derive(Args)]
pub struct CameraArgs {
    /// Image width, pixels (overrides camera.width).
    #[arg(long, value_name = "PIXELS")]
    pub width: Option<u32>,
    /// Image height, pixels (overrides camera.height).
    #[arg(long, value_name = "PIXELS")]
    pub height: Option<u32>,
    /// Eye position, metres (overrides camera.eye).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, allow_hyphen_values = true)]
    pub eye: Option<[f32; 3]>,
    /// Point looked at, metres (overrides camera.target).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, allow_hyphen_values = true)]
    pub target: Option<[f32; 3]>,
    /// Vertical field of view, degrees (overrides camera.fov_y_degrees).
    #[arg(long, value_name = "DEGREES")]
    pub fov: Option<f32>,
}

impl CameraArgs {
    /// `overrides` with the camera flags added.
    pub fn add_to(&self, overrides: Overrides) -> Overrides {
        Overrides {
            width: self.width,
            height: self.height,
            eye: self.eye,
            target: self.target,
            fov_y_degrees: self.fov,
            ..overrides
        }
    }
}

/// `X,Y,Z`: three numbers (their range is the scene's to check).
fn parse_point(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let numbers: Result<Vec<f32>, _> = parts.iter().map(|p| p.parse::<f32>()).collect();
    match numbers.as_deref() {
        Ok(&[x, y, z]) => Ok([x, y, z]),
        _ => Err(format!("'{s}': expected three numbers X,Y,Z")),
    }
}

/// Reads the scene with `overrides` (which should include `args.overrides()`),
/// on the thread pool `--threads` asks for.
pub fn load_with(args: &SolveArgs, overrides: &Overrides) -> Result<Scene, Error> {
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .map_err(|e| Error::invalid("--threads", e.to_string()))?;
    }
    let scene = Scene::load_with(&args.scene, overrides)?;
    check_import(&scene, args.strict, args.verbosity())?;
    Ok(scene)
}

/// With `strict`, refuses a scene whose import assumed anything; else prints
/// what it assumed to stderr, summarised by kind (each one when verbose).
pub fn check_import(
    scene: &Scene,
    strict: bool,
    verbosity: progress::Verbosity,
) -> Result<(), Error> {
    if strict && let Some(e) = diffusor::scene::strict_error(&scene.warnings) {
        return Err(e);
    }
    match verbosity {
        progress::Verbosity::Quiet => {}
        progress::Verbosity::Verbose => {
            for w in &scene.warnings {
                eprintln!("warning: {}", w.describe());
            }
        }
        _ => {
            let lines = diffusor::scene::summary(&scene.warnings);
            for line in &lines {
                eprintln!("warning: {line}");
            }
            if lines.len() < scene.warnings.len() {
                eprintln!(
                    "warning: (-v lists each of the {} warnings)",
                    scene.warnings.len()
                );
            }
        }
    }
    Ok(())
}

/// The mesh's warnings, grouped by what they say with the numbers left out
/// (a 1 368-face model can skip hundreds of faces for one reason): each group
/// one line with its count and first instance, or, when `all`, every warning.
pub fn mesh_warning_lines(warnings: &[String], all: bool) -> Vec<String> {
    if all {
        return warnings.to_vec();
    }
    let mut groups: Vec<(String, Vec<&String>)> = Vec::new();
    for w in warnings {
        // "object 'x' face 12: degenerate ...": the kind is what follows the place.
        let note = w.split_once(": ").map_or(w.as_str(), |(_, n)| n);
        let kind: String = note
            .split('\'')
            .enumerate()
            .map(|(i, part)| if i % 2 == 1 { "…" } else { part })
            .collect::<Vec<_>>()
            .join("'")
            .chars()
            .filter(|c| !c.is_ascii_digit())
            .collect();
        match groups.iter_mut().find(|(k, _)| *k == kind) {
            Some((_, list)) => list.push(w),
            None => groups.push((kind, vec![w])),
        }
    }
    groups
        .into_iter()
        .map(|(_, list)| match list.as_slice() {
            [one] => (*one).clone(),
            [first, ..] => format!(
                "{} faces like this one (-v lists each): {first}",
                list.len()
            ),
            [] => unreachable!("groups are never empty"),
        })
        .collect()
}

/// Prints the mesh's warnings (grouped unless `verbose`) and what the solve
/// did (`render` and `solve` alike).
pub fn print_solve(
    mesh: &Mesh,
    stats: &SolveStats,
    refinement: Option<&RefinementStats>,
    verbose: bool,
) {
    for w in mesh_warning_lines(&mesh.warnings, verbose) {
        eprintln!("warning: {w}");
    }
    eprintln!(
        "{} patches, {} elements, {} vertices; {} shots, {} rays, unshot {:.4} % ({:?})",
        mesh.patches.len(),
        mesh.elements.len(),
        mesh.vertices.len(),
        stats.shots,
        stats.rays,
        100.0 * stats.unshot_fraction,
        stats.stop_reason
    );
    if let Some(r) = refinement {
        eprintln!(
            "adaptive meshing: {} → {} elements in {} rounds, tolerance {}; {} nodes probed, {} leaves marked for a shadow boundary alone, {} held as sampling noise, {} new vertices ({:.2} s); stopped: {:?}",
            r.initial_elements,
            r.elements,
            r.rounds,
            r.tolerance,
            r.probes,
            r.shadow_marked,
            r.noise_held,
            r.regathered_vertices,
            r.regather_seconds,
            r.stop
        );
    }
}

/// Prints the metering result: one summary line, then any warning.
pub fn print_metering(metering: &Metering) {
    let [lo, hi] = metering.statistic_interval;
    eprintln!(
        "metering: {} diffusors ({} missed, {} dark, {} on other objects), {:?} irradiance {:.4} W/m² (95 % bootstrap {:.4} … {:.4}), median {:.4} W/m², m = {:.5}, exposure bias c = {:.4}",
        metering.diffusors.len(),
        metering.missed,
        metering.dark,
        metering.excluded,
        metering.statistic,
        metering.statistic_irradiance,
        lo,
        hi,
        metering.median_irradiance,
        metering.scale,
        metering.exposure_bias,
    );
    for w in &metering.warnings {
        eprintln!("warning: {w}");
    }
}

/// The incident-metering flags of `render`; they override the scene file's
/// `metering` settings.
#[derive(Args)]
pub struct MeterArgs {
    /// Exposure in stops: the exposure bias c = 2^EV (overrides
    /// metering.exposure_bias; 0 is c = 1, +1 twice as bright).
    #[arg(long, value_name = "EV", allow_hyphen_values = true)]
    pub exposure: Option<f32>,
    /// Automatic diffusor grid: N (N × N) or NxM (N columns, M rows)
    /// (overrides metering.grid).
    #[arg(long, value_name = "N[xM]", value_parser = parse_grid)]
    pub meter_grid: Option<[u32; 2]>,
    /// Scalar of a diffusor's RGB irradiance (overrides metering.scalar).
    #[arg(long, value_enum, value_name = "SCALAR")]
    pub meter_scalar: Option<diffusor::scene::MeterScalar>,
    /// Statistic of the diffusors that sets m: median, trimmed-mean:F or
    /// percentile:P (overrides metering.statistic).
    #[arg(long, value_name = "STATISTIC")]
    pub meter_statistic: Option<diffusor::scene::MeterStatistic>,
    /// How display values above 1 are clipped: per channel (hard), keeping the
    /// hue (hue), or a soft shoulder (soft) (overrides metering.clip).
    #[arg(long, value_enum, value_name = "MODE")]
    pub clip: Option<diffusor::scene::Clip>,
}

impl MeterArgs {
    /// `overrides` with the metering flags added.
    pub fn add_to(&self, overrides: Overrides) -> Overrides {
        Overrides {
            exposure_bias: self.exposure.map(f32::exp2),
            meter_grid: self.meter_grid,
            meter_scalar: self.meter_scalar,
            meter_statistic: self.meter_statistic,
            clip: self.clip,
            ..overrides
        }
    }
}

/// `N` or `NxM`: a grid's columns and rows (their range is the scene's to check).
fn parse_grid(s: &str) -> Result<[u32; 2], String> {
    let parse = |v: &str| v.trim().parse::<u32>().ok();
    match s.split_once(['x', 'X']) {
        None => parse(s).map(|n| [n, n]),
        Some((c, r)) => parse(c).zip(parse(r)).map(|(c, r)| [c, r]),
    }
    .ok_or_else(|| format!("'{s}': expected N or NxM (columns x rows), whole numbers"))
}

/// Prints the energy bookkeeping and the solve rate (`-v`).
pub fn print_energy(e: &SolveStats) {
    let w = |p: [f64; 3]| format!("{:.4} {:.4} {:.4}", p[0], p[1], p[2]);
    eprintln!(
        "energy (W, r g b): emitted {}, absorbed {}, unshot {}, lost {}",
        w(e.emitted_power),
        w(e.absorbed_power),
        w(e.unshot_power),
        w(e.lost_power)
    );
    if e.sky_power.iter().any(|p| *p != 0.0) {
        eprintln!(
            "energy (W, r g b): the sky delivered {} (part of emitted)",
            w(e.sky_power)
        );
    }
    if e.seconds > 0.0 {
        eprintln!(
            "solve rate: {:.1} shots/s, {:.3e} rays/s",
            e.shots as f64 / e.seconds,
            e.rays as f64 / e.seconds
        );
    }
}

/// Writes a JSON report atomically.
pub fn write_json(path: &std::path::Path, value: &impl serde::Serialize) -> Result<(), Error> {
    let json = serde_json::to_vec_pretty(value).map_err(|e| Error::Encode {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    diffusor::output_file::write_atomically(path, &json)
}

/// Meshes and solves with the progress bar and Ctrl-C handling the verbosity
/// asks for.
pub fn solve_with_progress(
    scene: &Scene,
    args: &SolveArgs,
) -> Result<diffusor::pipeline::Solved, Error> {
    solve_prepared_with_progress(diffusor::pipeline::prepare(scene)?, scene, args)
}

/// [`solve_with_progress`] of a scene already meshed by [`diffusor::pipeline::prepare`].
pub fn solve_prepared_with_progress(
    prepared: diffusor::pipeline::Prepared,
    scene: &Scene,
    args: &SolveArgs,
) -> Result<diffusor::pipeline::Solved, Error> {
    let mut progress = progress::SolveProgress::new(
        args.verbosity(),
        scene.solver.residual,
        scene.solver.max_shots,
    );
    prepared.solve(scene, |p| progress.observe(p))
}

/// The false-colour flags, shared by `render --false-color` and
/// `solve --colors false-color`.
#[derive(Args)]
pub struct FalseColorArgs {
    /// Show this quantity in false colour instead of the metered view:
    /// illuminance Y(E) (lx in a photometric scene, else W/m²) or luminance
    /// Y(L) (cd/m², else W/(sr·m²)); the image gets a legend on its right.
    #[arg(long, value_enum, value_name = "QUANTITY")]
    pub false_color: Option<diffusor::false_color::Quantity>,
    /// With false colour: linear or log10 placement of values on the colour map.
    #[arg(long, value_enum, value_name = "SCALE")]
    pub scale: Option<diffusor::false_color::Scale>,
    /// With false colour: the values at the map's ends, A..B in the quantity's
    /// unit (default 0..max, or max/1000..max on a log scale); values outside
    /// take the end colours.
    #[arg(long, value_name = "A..B", allow_hyphen_values = true)]
    pub range: Option<String>,
}

impl FalseColorArgs {
    /// Whether `--scale` or `--range` was given (meaningless without false
    /// colour).
    pub fn names_a_mapping_flag(&self) -> Option<&'static str> {
        if self.scale.is_some() {
            Some("--scale")
        } else if self.range.is_some() {
            Some("--range")
        } else {
            None
        }
    }

    /// The mapping of `quantity` in `units`, with `max` the largest value
    /// shown (for the default range).
    pub fn mapping(
        &self,
        quantity: diffusor::false_color::Quantity,
        units: diffusor::units::Units,
        max: f32,
    ) -> Result<diffusor::false_color::FalseColor, Error> {
        use diffusor::false_color::{FalseColor, Range};
        let range = self
            .range
            .as_deref()
            .map(|text| Range::parse(text, "--range"))
            .transpose()?;
        FalseColor::new(
            quantity,
            units,
            self.scale.unwrap_or_default(),
            range,
            max,
            "--range",
        )
    }
}
