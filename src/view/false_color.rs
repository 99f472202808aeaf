//! The false-colour view: a scalar quantity per vertex rasterized, mapped
//! through [`crate::false_color`] per pixel, optional isolines, and a legend.
//!
//! **Quantity first, colour second.** The rasterizer interpolates the
//! attribute (q, 1, 0) per vertex: q the quantity, 1 a coverage mark (back
//! faces and empty samples are 0 in both). A pixel's box-filtered mean is then
//! (c·q̄, c, 0), c the fraction of its samples on front faces and q̄ the mean of
//! q over them, so q̄ = x/y is the interpolated quantity (never a mix with the
//! background) and is mapped once per pixel: bands and isolines sit where the
//! interpolated value crosses them, not where interpolated colours would.
//! The colour is blended with the background by c, so silhouettes stay
//! antialiased.
//!
//! **Isolines** run through every pixel whose band (interval between the
//! legend's interior ticks) differs from its right or lower neighbour's: a
//! line one pixel wide, on the low-x/low-y side of each crossing.
//!
//! **The legend** is a panel added to the right of the image (the image is
//! widened, so no surface is hidden): a vertical bar of the map, seven ticks
//! labelled in the unit, the quantity's name, unit and scale above it. The
//! end labels read "≤ A" / "≥ B" where values beyond the range clamp to the
//! end colours. Below [`LABELLED_LEGEND_MIN_HEIGHT`] pixels the text would not
//! be legible, and the panel keeps the bar and its ticks but no text.

use super::raster::{RadianceImage, Samples, rasterize};
use super::wireframe;
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::false_color::{FalseColor, TICK_INTERVALS, map_srgb, tick_label};
use crate::mesh::Mesh;
use glam::Vec3;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The font every label drawn into an image uses (the legend, the charts):
/// DejaVu Sans, shipped in `assets/fonts/` and compiled in, so a machine
/// without fonts draws the same text.
pub static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Below this image height the legend has no text (it would be under 10 px).
pub const LABELLED_LEGEND_MIN_HEIGHT: u32 = 160;

/// Where no front face is seen, and the legend panel's ground.
pub const BACKGROUND: [u8; 3] = [255, 255, 255];

/// The isolines' colour.
pub const ISOLINE: [u8; 3] = [0, 0, 0];

/// A rasterized quantity: what a false-colour image is made from.
pub struct QuantityImage {
    /// The raster of (q, 1, 0): its depth buffer serves overlays (the
    /// wireframe) as a radiance image's does.
    pub raster: RadianceImage,
}

impl QuantityImage {
    /// Rasterizes `values` (one per vertex, in the reported unit) through
    /// `camera`.
    pub fn new(camera: &Camera, mesh: &Mesh, values: &[f32], samples: Samples) -> Self {
        let attributes: Vec<Vec3> = values.iter().map(|&q| Vec3::new(q, 1.0, 0.0)).collect();
        Self {
            raster: rasterize(camera, mesh, &attributes, samples),
        }
    }

    /// Pixel `k`'s interpolated quantity and front-face coverage in [0, 1]
    /// (`None` where no sample shows a front face).
    pub fn value(&self, k: usize) -> Option<(f32, f32)> {
        let p = self.raster.pixels[k];
        (p.y > 0.0).then(|| (p.x / p.y, p.y.min(1.0)))
    }

    /// The largest interpolated quantity in the view (0 when nothing is seen):
    /// the default range's top.
    pub fn max(&self) -> f32 {
        (0..self.raster.pixels.len())
            .filter_map(|k| self.value(k))
            .map(|(q, _)| q)
            .fold(0.0, f32::max)
    }

    /// 8-bit sRGB pixels (RGB, row-major) of the image without its legend.
    pub fn pixels(&self, mapping: &FalseColor, isolines: bool) -> Vec<u8> {
        let (w, h) = (self.raster.width as usize, self.raster.height as usize);
        let bands: Vec<Option<usize>> = (0..w * h)
            .map(|k| self.value(k).map(|(q, _)| mapping.band(q)))
            .collect();
        let band = |k: usize| bands[k];
        let mut out = Vec::with_capacity(3 * w * h);
        for k in 0..w * h {
            let Some((q, coverage)) = self.value(k) else {
                out.extend(BACKGROUND);
                continue;
            };
            let (x, y) = (k % w, k / w);
            let b = band(k);
            let crosses = isolines
                && ((x + 1 < w && band(k + 1).is_some_and(|n| Some(n) != b))
                    || (y + 1 < h && band(k + w).is_some_and(|n| Some(n) != b)));
            let colour = if crosses { ISOLINE } else { mapping.srgb(q) };
            out.extend(blend(colour, BACKGROUND, coverage));
        }
        out
    }

    /// Draws the visible element edges over `pixels` (as from
    /// [`Self::pixels`]), depth-tested against this raster.
    pub fn draw_wireframe(&self, pixels: &mut [u8], camera: &Camera, mesh: &Mesh) {
        wireframe::draw_wireframe(pixels, &self.raster, camera, mesh);
    }
}

/// `a` over `b` with weight `w` in [0, 1], per 8-bit code (blending codes,
/// not light: a one-pixel silhouette's shade, not a measurement).
fn blend(a: [u8; 3], b: [u8; 3], w: f32) -> [u8; 3] {
    [0, 1, 2].map(|c| (a[c] as f32 * w + b[c] as f32 * (1.0 - w)).round() as u8)
}

/// The legend's layout for an image `height` pixels high.
#[derive(Clone, Copy, Debug)]
pub struct LegendLayout {
    /// Panel width, pixels.
    pub width: u32,
    /// The bar's columns.
    pub bar_x: (u32, u32),
    /// The bar's top (position 1) and bottom (position 0) rows.
    pub bar_y: (u32, u32),
    /// Label font size, pixels (0: no labels).
    pub font: u32,
}

impl LegendLayout {
    /// The layout for an image `height` pixels high.
    pub fn for_height(height: u32) -> Self {
        if height < LABELLED_LEGEND_MIN_HEIGHT {
            // The bar and ticks only, an eighth of the height wide (≥ 6 px).
            let width = (height / 8).max(6);
            let margin = height / 16;
            return Self {
                width,
                bar_x: (width / 4, width - width / 4),
                bar_y: (margin, height - 1 - margin),
                font: 0,
            };
        }
        // 16 px text at 480 rows, 10 at 300, never larger than 20.
        let font = (height / 30).clamp(10, 20);
        let width = font * 15 / 2;
        let title = font * 3;
        Self {
            width,
            bar_x: (font / 2, font / 2 + font * 3 / 2),
            bar_y: (title + font / 2, height - font),
            font,
        }
    }

    /// The column after the tick marks' right end, where labels start.
    pub fn tick_end(&self) -> u32 {
        (self.bar_x.1 + self.font.max(4) / 3).min(self.width - 1)
    }

    /// The row of position `t` in [0, 1] on the bar.
    pub fn row(&self, t: f32) -> u32 {
        let (top, bottom) = self.bar_y;
        (bottom as f32 - t * (bottom - top) as f32).round() as u32
    }
}

/// `pixels` (`width` × `height`, RGB) with the legend of `mapping` added to
/// their right; returns the new pixels and width.
pub fn with_legend(
    pixels: &[u8],
    width: u32,
    height: u32,
    mapping: &FalseColor,
) -> Result<(Vec<u8>, u32)> {
    let layout = LegendLayout::for_height(height);
    let panel = legend_panel(&layout, height, mapping)?;
    let (w, pw) = (width as usize, layout.width as usize);
    let mut out = Vec::with_capacity(3 * (w + pw) * height as usize);
    for y in 0..height as usize {
        out.extend_from_slice(&pixels[3 * w * y..3 * w * (y + 1)]);
        out.extend_from_slice(&panel[3 * pw * y..3 * pw * (y + 1)]);
    }
    Ok((out, width + layout.width))
}

fn legend_panel(layout: &LegendLayout, height: u32, mapping: &FalseColor) -> Result<Vec<u8>> {
    let pw = layout.width as usize;
    let mut panel: Vec<u8> = BACKGROUND
        .iter()
        .copied()
        .cycle()
        .take(3 * pw * height as usize)
        .collect();
    let mut put = |x: u32, y: u32, c: [u8; 3]| {
        let i = 3 * (y as usize * pw + x as usize);
        panel[i..i + 3].copy_from_slice(&c);
    };
    let (top, bottom) = layout.bar_y;
    for y in top..=bottom {
        let t = (bottom - y) as f32 / (bottom - top).max(1) as f32;
        for x in layout.bar_x.0..layout.bar_x.1 {
            put(x, y, map_srgb(t));
        }
    }
    // Tick marks across the bar's right edge.
    let tick_end = layout.tick_end();
    for k in 0..=TICK_INTERVALS {
        let y = layout.row(k as f32 / TICK_INTERVALS as f32);
        for x in layout.bar_x.0..tick_end {
            put(x, y, ISOLINE);
        }
    }
    if layout.font == 0 {
        return Ok(panel);
    }
    let fail = |e: String| Error::Encode {
        path: "legend".into(),
        message: e,
    };
    // Registering twice is harmless (the map entry is replaced).
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| fail("the shipped font does not parse".into()))?;
    {
        let root =
            BitMapBackend::with_buffer(&mut panel, (layout.width, height)).into_drawing_area();
        let font = layout.font as f64;
        let style = ("sans-serif", font).into_font().color(&BLACK);
        let left = style.pos(Pos::new(HPos::Left, VPos::Top));
        let x0 = (layout.font / 3) as i32;
        let line = (layout.font * 13 / 10) as i32;
        root.draw_text(mapping.quantity.name(), &left, (x0, x0))
            .map_err(|e| fail(e.to_string()))?;
        let subtitle = format!("{}, {}", mapping.unit, mapping.scale.name());
        root.draw_text(&subtitle, &left, (x0, x0 + line))
            .map_err(|e| fail(e.to_string()))?;
        let label_style = style.pos(Pos::new(HPos::Left, VPos::Center));
        let ticks = mapping.ticks();
        for (k, &value) in ticks.iter().enumerate() {
            let mut label = tick_label(value);
            if k == TICK_INTERVALS {
                label = format!("≥ {label}");
            } else if k == 0 && mapping.low > 0.0 {
                label = format!("≤ {label}");
            }
            let y = layout.row(k as f32 / TICK_INTERVALS as f32) as i32;
            root.draw_text(&label, &label_style, (tick_end as i32 + 2, y))
                .map_err(|e| fail(e.to_string()))?;
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(panel)
}
