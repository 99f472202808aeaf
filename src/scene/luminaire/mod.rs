//! Luminaires from photometric files (IES LM-63, EULUMDAT), placed in the
//! scene as goniometric [`PointLight`]s.
//!
//! A file is parsed ([`ies`], [`ldt`]) into a [`Photometry`]: the type C
//! [`Web`] in candela (the file's multipliers applied, symmetric forms
//! expanded), the luminous opening and, for IES, the tilt data. A scene's
//! `luminaires[i]` places one: `aim` is the direction of nadir (γ = 0),
//! C = 0 is world +x projected across the aim (+z when the aim is within
//! about 8° of ±x), turned by `rotation_degrees` about the aim, and
//! C = 90 is a quarter turn further, counter-clockwise seen from behind the
//! luminaire (from above, for a downlight), as both formats count C.
//!
//! Units. The web is in candela; the light's radiant intensity is
//! I[W·sr⁻¹] = I[cd] × multiplier × tilt factor / [`LUMENS_PER_WATT`] ×
//! colour, per channel. With the Rec. 709 luminance Y(white) = 1, a white
//! luminaire emits the web's lumens × multiplier (683·Y of its power in W);
//! a coloured one Y(colour) times that (the colour is a filter).
//!
//! Far and near field. Beyond five times the opening's largest dimension D
//! a luminaire is a point at its photometric centre ("rule of five": within
//! about 1 % of the area source). Nearer, at distance r, it is its opening
//! cut into n × n cells (n = ⌈5D/r⌉, 2 ≤ n ≤ [`MAX_NEAR_FIELD_CELLS`]), each
//! a point source at its cell's centre with I(ω)/n² towards its own
//! direction and its own shadow ray: each cell is then itself beyond five
//! of its sizes from the receiver. The opening is the file's length (along
//! C0–C180) × width (along C90–C270) rectangle, or disk, across the aim;
//! an opening with only a height is a segment along the aim.

mod ies;
mod ldt;
mod web;

pub use web::{Symmetry, Web};

use super::desc::LuminaireDesc;
use super::lights::{LUMENS_PER_WATT, PointLight};
use crate::error::{Error, Result};
use glam::{DVec3, Vec3};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Largest n of the near field's n × n cells: nearer than 5D/n a cell is no
/// longer far-field from the receiver, but 64 shadow rays per receiver is
/// the cost cap (only receivers within about 0.6·D pay it).
pub const MAX_NEAR_FIELD_CELLS: usize = 8;

/// The photometric file format.
#[derive(Clone, Debug, PartialEq)]
pub enum Format {
    /// IES LM-63, with the version line as written (`IESNA:LM-63-2002`, …;
    /// `LM-63-1986` for a file without one).
    Ies(String),
    /// EULUMDAT (`.ldt`).
    Eulumdat,
}

/// The luminous opening, metres (0 where the file gives none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Opening {
    /// Along the C0–C180 axis (a round opening's diameter).
    pub length: f64,
    /// Along the C90–C270 axis (0 for a round opening).
    pub width: f64,
    /// Along the luminaire's axis.
    pub height: f64,
    /// Round (disk of diameter `length`) rather than rectangular.
    pub round: bool,
}

impl Opening {
    /// The largest dimension D, metres, that sets the near field (5·D).
    pub fn largest(&self) -> f64 {
        self.length.max(self.width).max(self.height)
    }
}

/// An IES file's tilt data: candela multiplying factors against the tilt of
/// the lamp from its photometric (aimed straight down) position.
#[derive(Clone, Debug, PartialEq)]
pub struct Tilt {
    /// LM-63 lamp-to-luminaire geometry: 1 (lamp vertical), 2 or 3 (horizontal).
    pub geometry: u32,
    /// Tilt angles, degrees, increasing.
    pub angles: Vec<f64>,
    /// The multiplying factor at each angle.
    pub factors: Vec<f64>,
    /// The file and line where the tilt data starts (the .ies's TILT line or a tilt file's first).
    pub source: String,
}

impl Tilt {
    /// The factor at a tilt of `degrees`, linear between the given angles;
    /// `None` outside them.
    pub fn factor_at(&self, degrees: f64) -> Option<f64> {
        let (first, last) = (self.angles[0], self.angles[self.angles.len() - 1]);
        // The aim is f32 (its angle good to ~1e-5°): round-off must not
        // refuse a luminaire aimed at the range's end.
        let d = if (degrees - first).abs() < 1e-4 {
            first
        } else if (degrees - last).abs() < 1e-4 {
            last
        } else {
            degrees
        };
        if !(first..=last).contains(&d) {
            return None;
        }
        if self.angles.len() == 1 {
            return Some(self.factors[0]);
        }
        let i = self
            .angles
            .partition_point(|&a| a <= d)
            .clamp(1, self.angles.len() - 1)
            - 1;
        let t = (d - self.angles[i]) / (self.angles[i + 1] - self.angles[i]);
        Some(self.factors[i] + t * (self.factors[i + 1] - self.factors[i]))
    }
}

/// What a photometric file says about a luminaire, in its own frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Photometry {
    /// Which format and version.
    pub format: Format,
    /// Intensities in candela, the file's own multipliers applied.
    pub web: Web,
    /// The lamps' rated lumens the file states (lamps × lumens per lamp;
    /// EULUMDAT's lamp sets' total flux), `None` for absolute photometry.
    /// The web's own [`Web::flux`] is this times the luminaire's light
    /// output ratio: the candela values already include it, so nothing is
    /// rescaled.
    pub stated_lumens: Option<f64>,
    /// The luminous opening.
    pub opening: Opening,
    /// IES tilt data (`TILT=INCLUDE` or a tilt file); `None` for `TILT=NONE` and EULUMDAT.
    pub tilt: Option<Tilt>,
}

impl Photometry {
    /// Reads an `.ies` or `.ldt` file (by extension, any case). Errors name
    /// the file and, for a malformed one, the line.
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        // Manufacturers write Latin-1 names; only the numbers matter. A UTF-8
        // byte-order mark would hide an IES file's first keyword.
        let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(&bytes);
        let text = String::from_utf8_lossy(bytes);
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "ies" => ies::parse(&text, path),
            "ldt" => ldt::parse(&text, path),
            _ => Err(Error::Photometry {
                path: path.to_owned(),
                line: 1,
                message: "not a photometric file: the name must end in .ies (IES LM-63) or .ldt (EULUMDAT)".into(),
            }),
        }
    }
}

/// A luminaire placed in the scene: what [`PointLight::luminaire`] holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Luminaire {
    /// The photometric file, as resolved against the scene's folder.
    pub file: PathBuf,
    /// What the file says.
    pub photometry: Arc<Photometry>,
    /// Unit direction of nadir (γ = 0), world space.
    pub aim: Vec3,
    /// Unit direction of C = 0, γ = 90, world space (⟂ `aim`).
    pub c0: Vec3,
    /// Unit direction of C = 90, γ = 90, world space: (−aim) × c0.
    pub c90: Vec3,
    /// The scene's multiplier × the tilt factor at this aim (1 without tilt data).
    pub candela_scale: f64,
    /// The tilt factor alone, for reports.
    pub tilt_factor: f64,
}

impl Luminaire {
    /// The web's value towards unit world direction `omega` over its peak, in [0, 1].
    pub fn relative_towards(&self, omega: Vec3) -> f32 {
        let o = omega.as_dvec3();
        let cos_gamma = o.dot(self.aim.as_dvec3()).clamp(-1.0, 1.0);
        let c = o
            .dot(self.c90.as_dvec3())
            .atan2(o.dot(self.c0.as_dvec3()))
            .to_degrees();
        let web = &self.photometry.web;
        (web.candela(cos_gamma.acos().to_degrees(), c) / web.peak()) as f32
    }

    /// ∫ I dω / peak, sr: the web's flux over its peak candela.
    pub fn relative_solid_angle(&self) -> f64 {
        self.photometry.web.flux() / self.photometry.web.peak()
    }

    /// Lumens a white luminaire emits: the web's flux × multiplier × tilt factor.
    pub fn lumens(&self) -> f64 {
        self.photometry.web.flux() * self.candela_scale
    }

    /// The numbers a saved solution's fingerprint hashes: a moved, turned or
    /// re-filed luminaire is another scene.
    pub fn fingerprint(&self) -> [f32; 9] {
        [
            self.aim.x,
            self.aim.y,
            self.aim.z,
            self.c0.x,
            self.c0.y,
            self.c0.z,
            self.candela_scale as f32,
            self.photometry.web.flux() as f32,
            self.photometry.opening.largest() as f32,
        ]
    }

    /// Calls `f(position, weight)` for each point source that stands for the
    /// luminaire at `centre` as seen from `x`: the centre with weight 1 in
    /// the far field, the opening's n × n cells with 1/n² each in the near
    /// field (module docs). The weights sum to 1.
    pub fn for_each_source(&self, centre: Vec3, x: Vec3, mut f: impl FnMut(Vec3, f32)) {
        let o = self.photometry.opening;
        let d = o.largest() as f32;
        let r = (x - centre).length();
        if !(d > 0.0 && r < 5.0 * d) {
            f(centre, 1.0);
            return;
        }
        let n = ((5.0 * d / r).ceil() as usize).clamp(2, MAX_NEAR_FIELD_CELLS);
        let flat = o.length > 0.0 || o.width > 0.0;
        let (nu, nv) = if !flat {
            (n, 1)
        } else if o.round {
            (n, n)
        } else {
            (
                if o.length > 0.0 { n } else { 1 },
                if o.width > 0.0 { n } else { 1 },
            )
        };
        let weight = 1.0 / (nu * nv) as f32;
        for i in 0..nu {
            for j in 0..nv {
                // Cell centres in (−1, 1)².
                let u = 2.0 * (i as f32 + 0.5) / nu as f32 - 1.0;
                let v = 2.0 * (j as f32 + 0.5) / nv as f32 - 1.0;
                let offset = if !flat {
                    self.aim * (u * 0.5 * o.height as f32)
                } else if o.round {
                    let (a, b) = concentric_disk(u, v);
                    (self.c0 * a + self.c90 * b) * (0.5 * o.length as f32)
                } else {
                    self.c0 * (u * 0.5 * o.length as f32) + self.c90 * (v * 0.5 * o.width as f32)
                };
                f(centre + offset, weight);
            }
        }
    }
}

/// Shirley and Chiu's concentric map of the square (−1, 1)² onto the unit
/// disk: area-preserving, so equal cells of the square stay equal on the disk.
fn concentric_disk(u: f32, v: f32) -> (f32, f32) {
    use std::f32::consts::FRAC_PI_4;
    if u == 0.0 && v == 0.0 {
        return (0.0, 0.0);
    }
    let (r, phi) = if u.abs() > v.abs() {
        (u, FRAC_PI_4 * (v / u))
    } else {
        (v, 2.0 * FRAC_PI_4 - FRAC_PI_4 * (u / v))
    };
    (r * phi.cos(), r * phi.sin())
}

/// The world directions of C = 0 and C = 90 for a luminaire aimed along unit
/// `aim` and turned `rotation_degrees` about it (module docs).
pub fn c_axes(aim: Vec3, rotation_degrees: f32) -> (Vec3, Vec3) {
    let a = aim.as_dvec3();
    let reference = if a.x.abs() < 0.99 { DVec3::X } else { DVec3::Z };
    let c0 = (reference - a * reference.dot(a)).normalize();
    let up = -a;
    let (s, c) = (rotation_degrees as f64).to_radians().sin_cos();
    let c0 = c0 * c + up.cross(c0) * s;
    let c90 = up.cross(c0);
    (c0.as_vec3(), c90.as_vec3())
}

/// Validates the scene file's `luminaires[index]`, reads its file (relative
/// to `base`) and makes its light.
pub fn checked(index: usize, desc: &LuminaireDesc, base: &Path) -> Result<PointLight> {
    let name = format!("luminaires[{index}]");
    let fail = |m: String| Err(Error::invalid(&name, m));
    if !desc.position.iter().all(|c| c.is_finite()) {
        return fail(format!("position {:?} must be finite", desc.position));
    }
    let aim = Vec3::from(desc.aim);
    if !(aim.is_finite() && aim.length() > 0.0) {
        return fail(format!("aim {:?} must be finite and non-zero", desc.aim));
    }
    if !desc.rotation_degrees.is_finite() {
        return fail(format!(
            "rotation_degrees {} must be finite",
            desc.rotation_degrees
        ));
    }
    if !(desc.multiplier.is_finite() && desc.multiplier >= 0.0) {
        return fail(format!(
            "multiplier {} must be finite and ≥ 0",
            desc.multiplier
        ));
    }
    if !desc.color.iter().all(|c| c.is_finite() && *c >= 0.0) {
        return fail(format!(
            "color {:?} must be finite and ≥ 0 per channel",
            desc.color
        ));
    }
    let file = base.join(&desc.file);
    let photometry = Photometry::load(&file)?;
    let aim = aim.normalize();
    let tilt_factor = match &photometry.tilt {
        None => 1.0,
        Some(tilt) => {
            // The lamp tilts with the luminaire: its tilt is the aim's angle from straight down.
            let degrees = (-aim.y as f64).clamp(-1.0, 1.0).acos().to_degrees();
            if tilt.geometry != 1 && degrees > 0.5 {
                return fail(format!(
                    "{}: tilt data for lamp-to-luminaire geometry {} (a horizontal lamp) is applied only to a luminaire aimed straight down; this one is tilted {degrees:.1}° (geometry 1, a vertical lamp, is applied at any tilt)",
                    tilt.source, tilt.geometry
                ));
            }
            tilt.factor_at(degrees).ok_or_else(|| {
                Error::invalid(
                    &name,
                    format!(
                        "{}: the aim is tilted {degrees:.1}° from straight down, outside the tilt data's {}°–{}°",
                        tilt.source,
                        tilt.angles[0],
                        tilt.angles[tilt.angles.len() - 1]
                    ),
                )
            })?
        }
    };
    let (c0, c90) = c_axes(aim, desc.rotation_degrees);
    let candela_scale = desc.multiplier as f64 * tilt_factor;
    let peak = photometry.web.peak();
    let intensity = Vec3::from(desc.color) * ((peak * candela_scale) as f32 / LUMENS_PER_WATT);
    Ok(PointLight {
        name,
        position: Vec3::from(desc.position),
        intensity,
        spot: None,
        luminaire: Some(Arc::new(Luminaire {
            file,
            photometry: Arc::new(photometry),
            aim,
            c0,
            c90,
            candela_scale,
            tilt_factor,
        })),
    })
}

/// A reader of whitespace- (and comma-) separated numbers that remembers
/// each one's line, for the parsers' file:line errors.
struct Tokens<'a> {
    path: &'a Path,
    items: Vec<(&'a str, usize)>,
    next: usize,
    /// The line to blame when the numbers run out.
    last_line: usize,
}

impl<'a> Tokens<'a> {
    /// The tokens of `lines` (1-based line number, text).
    fn new(path: &'a Path, lines: impl Iterator<Item = (usize, &'a str)>) -> Self {
        let mut items = Vec::new();
        let mut last_line = 1;
        for (n, line) in lines {
            last_line = n;
            items.extend(
                line.split(|c: char| c.is_whitespace() || c == ',')
                    .filter(|t| !t.is_empty())
                    .map(|t| (t, n)),
            );
        }
        Self {
            path,
            items,
            next: 0,
            last_line,
        }
    }

    fn error(&self, line: usize, message: String) -> Error {
        Error::Photometry {
            path: self.path.to_owned(),
            line,
            message,
        }
    }

    /// The next number (`what` names it in errors) and its line.
    fn number(&mut self, what: &str) -> Result<(f64, usize)> {
        let Some(&(text, line)) = self.items.get(self.next) else {
            return Err(self.error(
                self.last_line,
                format!("the file ends where {what} was expected"),
            ));
        };
        self.next += 1;
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok((v, line)),
            _ => Err(self.error(line, format!("`{text}` is not a number ({what})"))),
        }
    }

    /// The next number, which must be a whole number in `range`.
    fn count(&mut self, what: &str, range: std::ops::RangeInclusive<i64>) -> Result<(i64, usize)> {
        let (v, line) = self.number(what)?;
        if v.fract() != 0.0 || !range.contains(&(v as i64)) {
            return Err(self.error(
                line,
                format!(
                    "{what} is {v}: expected a whole number from {} to {}",
                    range.start(),
                    range.end()
                ),
            ));
        }
        Ok((v as i64, line))
    }

    /// `n` numbers, each checked by `check` (a message for a bad one).
    fn list(&mut self, n: usize, what: &str) -> Result<Vec<(f64, usize)>> {
        (0..n).map(|_| self.number(what)).collect()
    }

    /// The line of the first token not read, if any is left.
    fn leftover(&self) -> Option<(&'a str, usize)> {
        self.items.get(self.next).copied()
    }
}

/// Checks that angles are strictly increasing; the error names the line of the first that is not.
fn increasing(tokens: &Tokens, angles: &[(f64, usize)], what: &str) -> Result<()> {
    for w in angles.windows(2) {
        if w[1].0 <= w[0].0 {
            return Err(tokens.error(
                w[1].1,
                format!("{what} are not increasing: {} follows {}", w[1].0, w[0].0),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An IES file saved with a UTF-8 byte-order mark reads as without it
    /// (the bundled downlight, copied with one in front).
    #[test]
    fn an_ies_file_with_a_byte_order_mark_reads_as_without() {
        let original = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/downlight.ies");
        let dir = std::env::temp_dir().join(format!("diffusor-ies-bom-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let copy = dir.join("downlight.ies");
        let mut bytes = b"\xef\xbb\xbf".to_vec();
        bytes.extend(std::fs::read(&original).unwrap());
        std::fs::write(&copy, bytes).unwrap();
        let (a, b) = (Photometry::load(&original), Photometry::load(&copy));
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(format!("{:?}", a.unwrap()), format!("{:?}", b.unwrap()));
    }

    #[test]
    fn the_c_axes_are_right_handed_about_the_up_direction() {
        // A downlight: C0 = +x; C90 a quarter turn counter-clockwise seen from above (−z).
        let (c0, c90) = c_axes(Vec3::NEG_Y, 0.0);
        assert!((c0 - Vec3::X).length() < 1e-6 && (c90 - Vec3::NEG_Z).length() < 1e-6);
        // Turned 90° about the aim, C0 goes where C90 was.
        let (c0r, _) = c_axes(Vec3::NEG_Y, 90.0);
        assert!((c0r - c90).length() < 1e-6, "{c0r}");
        // Orthonormal frames for aims along and across the reference axis.
        let mut checked = 0;
        for aim in [
            Vec3::X,
            Vec3::NEG_X,
            Vec3::Y,
            Vec3::new(1.0, -2.0, 0.5).normalize(),
        ] {
            for rot in [0.0, 33.0, -120.0] {
                let (c0, c90) = c_axes(aim, rot);
                assert!(c0.dot(aim).abs() < 1e-6 && c90.dot(aim).abs() < 1e-6);
                assert!(c0.dot(c90).abs() < 1e-6);
                assert!((c0.length() - 1.0).abs() < 1e-6 && (c90.length() - 1.0).abs() < 1e-6);
                // c0 × c90 points along the aim's opposite (up) for a right-handed C.
                assert!((c0.cross(c90) + aim).length() < 1e-5);
                checked += 1;
            }
        }
        assert_eq!(checked, 12);
    }

    #[test]
    fn the_concentric_map_keeps_cell_areas_equal() {
        // Equal-area: uniform points on the square land uniformly on the disk,
        // so the fraction inside radius ρ is ρ². A 200 × 200 grid: the
        // staircase error at a circle is about its perimeter in cells / cells, < 1 %.
        let n = 200;
        let mut inside = 0;
        for i in 0..n {
            for j in 0..n {
                let u = 2.0 * (i as f32 + 0.5) / n as f32 - 1.0;
                let v = 2.0 * (j as f32 + 0.5) / n as f32 - 1.0;
                let (a, b) = concentric_disk(u, v);
                assert!(a * a + b * b <= 1.0 + 1e-6);
                inside += (a * a + b * b < 0.25) as usize;
            }
        }
        let fraction = inside as f64 / (n * n) as f64;
        assert!((fraction - 0.25).abs() < 0.01, "{fraction}");
    }

    #[test]
    fn the_tilt_factor_interpolates_and_refuses_outside_its_angles() {
        let tilt = Tilt {
            geometry: 1,
            angles: vec![0.0, 30.0, 90.0],
            factors: vec![1.0, 0.9, 0.6],
            source: "t.ies:3".into(),
        };
        assert_eq!(tilt.factor_at(0.0), Some(1.0));
        assert!((tilt.factor_at(15.0).unwrap() - 0.95).abs() < 1e-12);
        assert!((tilt.factor_at(60.0).unwrap() - 0.75).abs() < 1e-12);
        assert_eq!(tilt.factor_at(90.0 + 5e-5), Some(0.6));
        assert_eq!(tilt.factor_at(91.0), None);
    }
}
