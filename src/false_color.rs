//! False colour: one scalar quantity on the surfaces (illuminance or
//! luminance, in the scene's reported units) shown through a colour map, for
//! the view and for exported meshes alike.
//!
//! **The colour map** is viridis (van der Walt & Smith, matplotlib 2015),
//! given here as ten control points read off the published map at
//! t = 0, 1/9, …, 1 and joined linearly in sRGB code values. It was chosen
//! because its CIE lightness L* rises monotonically from end to end (so the
//! order of values reads even in grey print or to a colour-blind reader,
//! which a rainbow or turbo-like map does not give: their lightness peaks
//! in the middle), and its steps are close to perceptually uniform, so equal
//! differences of the quantity look equally different. `tests` checks the
//! monotone lightness of the table as written.
//!
//! **The mapping.** A value q (lux, cd/m², W/m² or W/(sr·m²)) sits at
//! t = (q − A)/(B − A) on a linear scale, or t = log10(q/A)/log10(B/A) on a
//! log scale (A > 0), for the range A..B; t is clamped to [0, 1], so values
//! outside the range take the end colours (the legend says "≤ A", "≥ B").
//! Ticks are seven values evenly spaced in t (six intervals: on the default
//! log range of three decades, every half decade).

use crate::color::luminance;
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::solve::Solution;
use crate::units::Units;
use glam::Vec3;
use serde::Serialize;

/// Viridis at t = k/9, k = 0..=9, sRGB code values.
const VIRIDIS: [[u8; 3]; 10] = [
    [68, 1, 84],
    [72, 40, 120],
    [62, 74, 137],
    [49, 104, 142],
    [38, 130, 142],
    [31, 158, 137],
    [53, 183, 121],
    [109, 205, 89],
    [180, 222, 44],
    [253, 231, 37],
];

/// Intervals between the legend's ticks (so `TICK_INTERVALS + 1` ticks).
pub const TICK_INTERVALS: usize = 6;

/// The decades a default log range spans below the maximum: max/1000..max.
pub const DEFAULT_LOG_DECADES: f32 = 3.0;

/// The quantity false colour shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Y(E) with ambient: W·m⁻², or illuminance 683·Y(E) in lux for a
    /// photometric scene.
    Illuminance,
    /// Y(L), L = Le + ρE/π with ambient: W·sr⁻¹·m⁻², or 683·Y(L) in cd/m².
    Luminance,
}

impl Quantity {
    /// Its name, as on the command line and in the legend.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Illuminance => "illuminance",
            Quantity::Luminance => "luminance",
        }
    }

    /// Its unit in the scene's reported units ("lx", "cd/m²", "W/m²",
    /// "W/(sr·m²)").
    pub fn unit(self, units: Units) -> &'static str {
        match self {
            Quantity::Illuminance => units.irradiance_unit(),
            Quantity::Luminance => units.radiance_unit(),
        }
    }

    /// The quantity at every vertex of a solution, in the scene's reported
    /// units: what the view interpolates and an export colours by.
    pub fn per_vertex(self, units: Units, mesh: &Mesh, solution: &Solution) -> Vec<f32> {
        (0..mesh.vertices.len())
            .map(|v| match self {
                Quantity::Illuminance => units.illuminance(solution.shown_irradiance(v)),
                Quantity::Luminance => {
                    luminance(solution.radiance(mesh, v)) * units.reported_per_channel()
                }
            })
            .collect()
    }
}

/// Linear or logarithmic placement of values along the colour map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// t = (q − A)/(B − A).
    #[default]
    Linear,
    /// t = log10(q/A)/log10(B/A), A > 0.
    Log,
}

impl Scale {
    /// Its name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
        }
    }
}

/// A range `A..B` as given on the command line, in the quantity's reported
/// unit; checked against the scale by [`FalseColor::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// A: the value at the map's first colour.
    pub low: f32,
    /// B: the value at its last colour.
    pub high: f32,
}

impl Range {
    /// Parses `A..B` (two finite numbers, A < B). `flag` names the option in
    /// the error.
    pub fn parse(text: &str, flag: &str) -> Result<Self> {
        let bad = |why: String| Error::invalid(flag, format!("{text:?}: {why}"));
        let (a, b) = text
            .split_once("..")
            .ok_or_else(|| bad("expected A..B, two numbers".into()))?;
        let number = |s: &str| -> Result<f32> {
            match s.trim().parse::<f32>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(bad(format!("{:?} is not a finite number", s.trim()))),
            }
        };
        let (low, high) = (number(a)?, number(b)?);
        if low >= high {
            return Err(bad(format!("A = {low} must be less than B = {high}")));
        }
        Ok(Self { low, high })
    }
}

/// A resolved false-colour mapping: quantity, unit, scale and range.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FalseColor {
    /// What is shown.
    pub quantity: Quantity,
    /// Its unit as printed.
    pub unit: &'static str,
    /// How values are placed along the map.
    pub scale: Scale,
    /// A, the value of the first colour (> 0 on a log scale).
    pub low: f32,
    /// B, the value of the last colour (> A).
    pub high: f32,
    /// Whether the range was chosen from the data (`max`) rather than given.
    pub default_range: bool,
}

impl FalseColor {
    /// The mapping for `range`, or when it is `None` the default from the
    /// largest value shown, `max`: 0..max on a linear scale, max/1000..max on
    /// a log scale. With no positive value to show, the default is 0..1
    /// (linear) or 0.001..1 (log) so an unlit view still renders. `flag` names
    /// the range option in errors.
    pub fn new(
        quantity: Quantity,
        units: Units,
        scale: Scale,
        range: Option<Range>,
        max: f32,
        flag: &str,
    ) -> Result<Self> {
        let default_range = range.is_none();
        let top = if max > 0.0 && max.is_finite() {
            max
        } else {
            1.0
        };
        let Range { low, high } = range.unwrap_or(match scale {
            Scale::Linear => Range {
                low: 0.0,
                high: top,
            },
            Scale::Log => Range {
                low: top / 10f32.powf(DEFAULT_LOG_DECADES),
                high: top,
            },
        });
        if scale == Scale::Log && low <= 0.0 {
            return Err(Error::invalid(
                flag,
                format!("a log scale needs a positive lower bound, not {low}"),
            ));
        }
        Ok(Self {
            quantity,
            unit: quantity.unit(units),
            scale,
            low,
            high,
            default_range,
        })
    }

    /// Where `value` sits along the map, clamped to [0, 1] (NaN → 0).
    pub fn position(&self, value: f32) -> f32 {
        let t = match self.scale {
            Scale::Linear => (value - self.low) / (self.high - self.low),
            Scale::Log => {
                if value <= 0.0 {
                    0.0
                } else {
                    (value / self.low).log10() / (self.high / self.low).log10()
                }
            }
        };
        if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) }
    }

    /// The value at position `t` in [0, 1]: the inverse of [`Self::position`]
    /// inside the range.
    pub fn value_at(&self, t: f32) -> f32 {
        match self.scale {
            Scale::Linear => self.low + t * (self.high - self.low),
            Scale::Log => self.low * (self.high / self.low).powf(t),
        }
    }

    /// The sRGB colour of `value`.
    pub fn srgb(&self, value: f32) -> [u8; 3] {
        map_srgb(self.position(value))
    }

    /// The colour of `value` as linear RGB in [0, 1] (for glTF's COLOR_0 and
    /// other linear colour slots).
    pub fn linear(&self, value: f32) -> Vec3 {
        Vec3::from_array(self.srgb(value).map(srgb_decode))
    }

    /// The legend's tick values, A first, B last, evenly spaced in position.
    pub fn ticks(&self) -> Vec<f32> {
        (0..=TICK_INTERVALS)
            .map(|k| match k {
                0 => self.low,
                TICK_INTERVALS => self.high,
                _ => self.value_at(k as f32 / TICK_INTERVALS as f32),
            })
            .collect()
    }

    /// Which band between the interior ticks `value` falls in (0 below the
    /// first interior tick, `TICK_INTERVALS − 1` above the last): an isoline
    /// runs where neighbouring values fall in different bands.
    pub fn band(&self, value: f32) -> usize {
        self.ticks()[1..TICK_INTERVALS]
            .iter()
            .filter(|&&tick| value >= tick)
            .count()
    }

    /// One line describing the mapping, for notes and file metadata:
    /// "illuminance in lx, log scale, 0.5..500 (default: max/1000..max),
    /// clamped outside".
    pub fn describe(&self) -> String {
        let origin = match (self.default_range, self.scale) {
            (false, _) => "given",
            (true, Scale::Linear) => "default: 0..max",
            (true, Scale::Log) => "default: max/1000..max",
        };
        format!(
            "{} in {}, {} scale, {}..{} ({origin}), clamped outside",
            self.quantity.name(),
            self.unit,
            self.scale.name(),
            tick_label(self.low),
            tick_label(self.high)
        )
    }
}

/// The colour map at position `t` (clamped to [0, 1]), sRGB code values.
pub fn map_srgb(t: f32) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f32;
    let k = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - k as f32;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    [0, 1, 2].map(|c| (a[c] as f32 + f * (b[c] as f32 - a[c] as f32)).round() as u8)
}

/// The sRGB transfer function's inverse (IEC 61966-2-1) for one 8-bit code.
fn srgb_decode(code: u8) -> f32 {
    let v = code as f32 / 255.0;
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// A tick value to three significant digits without trailing zeros ("0",
/// "12.5", "1230", "0.00123").
pub fn tick_label(v: f32) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    // Round to three significant digits before printing, so 12345 reads 12300.
    let magnitude = 10f64.powi(v.abs().log10().floor() as i32 - 2);
    let rounded = (v as f64 / magnitude).round() * magnitude;
    let s = format!("{rounded:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CIE L* of an sRGB colour (D65 white, Y from the Rec. 709 weights).
    fn lightness(c: [u8; 3]) -> f32 {
        let y = luminance(Vec3::from_array(c.map(srgb_decode)));
        if y > 216.0 / 24389.0 {
            116.0 * y.cbrt() - 16.0
        } else {
            y * 24389.0 / 27.0
        }
    }

    /// The map's lightness rises strictly at every control point and
    /// never falls between them. Sampled at 1024 positions (about 113 per
    /// segment, finer than the 8-bit steps of the steepest channel), each
    /// step may fall by no more than the rounding to 8 bits allows: half a
    /// code value in each channel moves L* by < 0.25 near black and less
    /// above, so −0.25 is the allowance.
    #[test]
    fn lightness_rises_from_end_to_end() {
        let l: Vec<f32> = VIRIDIS.iter().map(|&c| lightness(c)).collect();
        for k in 1..l.len() {
            assert!(l[k] > l[k - 1] + 1.0, "control point {k}: {l:?}");
        }
        let samples = 1024;
        let mut checked = 0;
        let mut previous = lightness(map_srgb(0.0));
        for i in 1..=samples {
            let now = lightness(map_srgb(i as f32 / samples as f32));
            assert!(
                now >= previous - 0.25,
                "t = {i}/{samples}: {previous} → {now}"
            );
            previous = now;
            checked += 1;
        }
        assert_eq!(checked, samples);
        // The ends are the table's ends: dark violet and light yellow, at
        // least two thirds of the L* scale apart (the contrast asked of a map
        // that must read in grey; viridis spans about 76).
        assert_eq!(map_srgb(0.0), VIRIDIS[0]);
        assert_eq!(map_srgb(1.0), VIRIDIS[9]);
        assert!(l[9] - l[0] > 100.0 * 2.0 / 3.0, "{l:?}");
    }

    fn mapping(scale: Scale, low: f32, high: f32) -> FalseColor {
        FalseColor::new(
            Quantity::Illuminance,
            Units::Photometric,
            scale,
            Some(Range { low, high }),
            0.0,
            "--range",
        )
        .unwrap()
    }

    /// Linear: A → 0, B → 1, the midpoint → ½ (exact in f32 for these
    /// values), outside clamps to the end colours.
    #[test]
    fn linear_range_maps_its_ends_and_clamps_outside() {
        let m = mapping(Scale::Linear, 100.0, 500.0);
        assert_eq!(m.position(100.0), 0.0);
        assert_eq!(m.position(300.0), 0.5);
        assert_eq!(m.position(500.0), 1.0);
        assert_eq!(m.srgb(50.0), VIRIDIS[0]);
        assert_eq!(m.srgb(1e6), VIRIDIS[9]);
        assert_eq!(m.srgb(f32::NAN), VIRIDIS[0]);
        assert_eq!(m.unit, "lx");
        let ticks = m.ticks();
        assert_eq!(ticks.len(), TICK_INTERVALS + 1);
        assert_eq!((ticks[0], ticks[6]), (100.0, 500.0));
        // Bands: below the first interior tick (166.7) is 0, above the last
        // (433.3) is 5.
        assert_eq!(m.band(150.0), 0);
        assert_eq!(m.band(300.0), 3);
        assert_eq!(m.band(450.0), 5);
    }

    /// Log: each decade of 1..1000 is a third of the map. Tolerance: f32
    /// log10 and division, a few ulp of 1 (1e-6).
    #[test]
    fn log_scale_puts_decades_at_equal_steps() {
        let m = mapping(Scale::Log, 1.0, 1000.0);
        let mut checked = 0;
        for (value, t) in [
            (1.0, 0.0),
            (10.0, 1.0 / 3.0),
            (100.0, 2.0 / 3.0),
            (1000.0, 1.0),
        ] {
            assert!(
                (m.position(value) - t).abs() < 1e-6,
                "{value}: {}",
                m.position(value)
            );
            checked += 1;
        }
        assert_eq!(checked, 4);
        // Zero and negatives clamp to the first colour, not NaN.
        assert_eq!(m.position(0.0), 0.0);
        assert_eq!(m.position(-5.0), 0.0);
        // Ticks every half decade: 1, 3.16, 10, 31.6, 100, 316, 1000.
        let ticks = m.ticks();
        assert!((ticks[2] - 10.0).abs() < 1e-4 && (ticks[4] - 100.0).abs() < 1e-3);
        assert_eq!(tick_label(ticks[1]), "3.16");
    }

    /// Defaults: 0..max and max/1000..max; an unlit view still maps.
    #[test]
    fn default_ranges_follow_the_maximum() {
        let lin = FalseColor::new(
            Quantity::Luminance,
            Units::Radiometric,
            Scale::Linear,
            None,
            40.0,
            "--range",
        )
        .unwrap();
        assert_eq!((lin.low, lin.high), (0.0, 40.0));
        assert_eq!(lin.unit, "W/(sr·m²)");
        assert!(
            lin.describe().contains("default: 0..max"),
            "{}",
            lin.describe()
        );
        let log = FalseColor::new(
            Quantity::Luminance,
            Units::Photometric,
            Scale::Log,
            None,
            500.0,
            "--range",
        )
        .unwrap();
        assert!((log.low - 0.5).abs() < 1e-6 && log.high == 500.0, "{log:?}");
        assert_eq!(log.unit, "cd/m²");
        let dark = FalseColor::new(
            Quantity::Illuminance,
            Units::Radiometric,
            Scale::Log,
            None,
            0.0,
            "--range",
        )
        .unwrap();
        assert_eq!(dark.high, 1.0);
    }

    /// Bad ranges are refused naming the flag.
    #[test]
    fn bad_ranges_name_the_flag() {
        let mut checked = 0;
        for text in ["5..1", "1..1", "a..2", "1..", "12", "1..inf"] {
            let err = Range::parse(text, "--range").unwrap_err().to_string();
            assert!(err.contains("--range"), "{text}: {err}");
            checked += 1;
        }
        assert_eq!(checked, 6);
        assert_eq!(
            Range::parse(" 0.5 .. 2e3", "--range").unwrap(),
            Range {
                low: 0.5,
                high: 2000.0
            }
        );
        let log = FalseColor::new(
            Quantity::Illuminance,
            Units::Radiometric,
            Scale::Log,
            Some(Range::parse("0..10", "--range").unwrap()),
            1.0,
            "--range",
        );
        assert!(log.unwrap_err().to_string().contains("--range"));
    }

    #[test]
    fn tick_labels_have_three_significant_digits() {
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(12345.0), "12300");
        assert_eq!(tick_label(12.5), "12.5");
        assert_eq!(tick_label(0.001234), "0.00123");
        assert_eq!(tick_label(500.0), "500");
    }
}
