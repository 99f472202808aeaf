//! A type C photometric web: luminous intensity I(γ, C) in candela on a grid
//! of vertical angles γ (from nadir, 0 = straight down, 180 = straight up)
//! and horizontal angles C (about the luminaire's axis, counter-clockwise
//! seen from above, as LM-63 and EULUMDAT count them), expanded from a
//! file's symmetric form to the full circle.
//!
//! Interpolation is bilinear in (γ, C) in degrees, periodic in C (the web
//! always holds both C = 0 and C = 360, the same plane), and zero outside
//! the γ range the file gives. [`Web::flux`] integrates exactly that
//! interpolant, so the power the solver books is the power the lights
//! deliver, with no quadrature error of its own.

use std::f64::consts::PI;

/// A web expanded to the full circle (or one plane, rotationally symmetric).
#[derive(Clone, PartialEq)]
pub struct Web {
    /// Vertical angles, degrees, strictly increasing, within [0, 180], ≥ 2.
    gamma: Vec<f64>,
    /// Horizontal angles, degrees, strictly increasing from 0 to 360; or the
    /// single angle 0 for a rotationally symmetric web.
    c: Vec<f64>,
    /// Candela, ≥ 0: `cd[ic * gamma.len() + ig]`.
    cd: Vec<f64>,
}

impl std::fmt::Debug for Web {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Web {{ {} γ in [{}, {}], {} C planes, peak {} cd }}",
            self.gamma.len(),
            self.gamma[0],
            self.gamma[self.gamma.len() - 1],
            self.c.len(),
            self.peak()
        )
    }
}

/// A horizontal symmetry the file's set of C planes implies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Symmetry {
    /// One plane: the same in every C.
    Rotational,
    /// C in [0, 90] given: I(C) = I(180 − C) = I(360 − C).
    Quadrant,
    /// C in [0, 180] given: symmetric about the C0–C180 plane, I(C) = I(360 − C).
    AboutC0C180,
    /// C in [90, 270] given: symmetric about the C90–C270 plane, I(C) = I(180 − C).
    AboutC90C270,
    /// The whole circle given (C = 360, if absent, is C = 0 again).
    None,
}

impl Web {
    /// Expands planes `planes` (C angle in degrees, candela per γ of
    /// `gamma`) by `symmetry`. The caller has checked the angles (increasing,
    /// within range, consistent with the symmetry) and the values (finite, ≥ 0).
    pub fn expanded(gamma: Vec<f64>, planes: Vec<(f64, Vec<f64>)>, symmetry: Symmetry) -> Self {
        let mirrors: &[fn(f64) -> f64] = match symmetry {
            Symmetry::Rotational => {
                let cd = planes.into_iter().next().expect("one plane").1;
                return Self {
                    gamma,
                    c: vec![0.0],
                    cd,
                };
            }
            Symmetry::Quadrant => &[
                |c| (180.0 - c).rem_euclid(360.0),
                |c| (360.0 - c).rem_euclid(360.0),
            ],
            Symmetry::AboutC0C180 => &[|c| (360.0 - c).rem_euclid(360.0)],
            Symmetry::AboutC90C270 => &[|c| (180.0 - c).rem_euclid(360.0)],
            Symmetry::None => &[],
        };
        let mut all = planes;
        // Mirror until closed: the quadrant needs two rounds (0–90 → 90–180 → 180–360).
        for _ in 0..2 {
            let mut added = Vec::new();
            for m in mirrors {
                for (c, v) in &all {
                    added.push((m(*c), v.clone()));
                }
            }
            all.extend(added);
        }
        // C = 0 and C = 360 are the same plane: keep both ends of the period.
        let zero = all
            .iter()
            .find(|(c, _)| *c == 0.0 || *c == 360.0)
            .map(|(_, v)| v.clone());
        if let Some(v) = zero {
            all.push((0.0, v.clone()));
            all.push((360.0, v));
        }
        all.sort_by(|a, b| a.0.total_cmp(&b.0));
        all.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-9);
        let c = all.iter().map(|(c, _)| *c).collect();
        let cd = all.into_iter().flat_map(|(_, v)| v).collect();
        Self { gamma, c, cd }
    }

    /// The vertical angles, degrees.
    pub fn gamma(&self) -> &[f64] {
        &self.gamma
    }

    /// The horizontal angles, degrees (0…360, or the single 0).
    pub fn c(&self) -> &[f64] {
        &self.c
    }

    /// The largest candela value.
    pub fn peak(&self) -> f64 {
        self.cd.iter().copied().fold(0.0, f64::max)
    }

    /// Every value times `factor`.
    pub fn scaled(mut self, factor: f64) -> Self {
        for v in &mut self.cd {
            *v *= factor;
        }
        self
    }

    fn at(&self, ic: usize, ig: usize) -> f64 {
        self.cd[ic * self.gamma.len() + ig]
    }

    /// Interpolated candela at vertical angle `gamma` and horizontal angle
    /// `c`, degrees (any `c`: it is taken modulo 360); 0 outside the γ range.
    /// `a + t·(b − a)` keeps equal neighbours exact.
    pub fn candela(&self, gamma: f64, c: f64) -> f64 {
        let (g0, g1) = (self.gamma[0], self.gamma[self.gamma.len() - 1]);
        if !(gamma >= g0 && gamma <= g1) {
            return 0.0;
        }
        let (ig, t) = bracket(&self.gamma, gamma);
        let along_gamma = |ic: usize| {
            let a = self.at(ic, ig);
            a + t * (self.at(ic, ig + 1) - a)
        };
        if self.c.len() == 1 {
            return along_gamma(0);
        }
        let (ic, s) = bracket(&self.c, c.rem_euclid(360.0));
        let a = along_gamma(ic);
        a + s * (along_gamma(ic + 1) - a)
    }

    /// Luminous flux Φ = ∫∫ I(γ, C) sin γ dγ dC of the bilinear interpolant,
    /// lm for a web in cd, exactly (closed-form weights per cell; module docs).
    pub fn flux(&self) -> f64 {
        let ng = self.gamma.len();
        // ∫ over one γ interval of (weight of its lower, upper value) × sin γ.
        let weights: Vec<(f64, f64)> = (0..ng - 1)
            .map(|i| {
                let (a, b) = (self.gamma[i].to_radians(), self.gamma[i + 1].to_radians());
                let d = b - a;
                let s = a.cos() - b.cos();
                let upper = -b.cos() + (b.sin() - a.sin()) / d;
                (s - upper, upper)
            })
            .collect();
        let plane = |ic: usize| -> f64 {
            weights
                .iter()
                .enumerate()
                .map(|(i, (w0, w1))| w0 * self.at(ic, i) + w1 * self.at(ic, i + 1))
                .sum()
        };
        if self.c.len() == 1 {
            return 2.0 * PI * plane(0);
        }
        // Linear in C between planes: the trapezoid rule is exact.
        (0..self.c.len() - 1)
            .map(|ic| {
                (self.c[ic + 1] - self.c[ic]).to_radians() * 0.5 * (plane(ic) + plane(ic + 1))
            })
            .sum()
    }
}

/// The interval of `xs` (increasing, ≥ 2 values) that holds `x`, clamped, and
/// the fraction of the way through it.
fn bracket(xs: &[f64], x: f64) -> (usize, f64) {
    let i = xs.partition_point(|&v| v <= x).clamp(1, xs.len() - 1) - 1;
    let t = ((x - xs[i]) / (xs[i + 1] - xs[i])).clamp(0.0, 1.0);
    (i, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn steps(from: f64, to: f64, step: f64) -> Vec<f64> {
        let n = ((to - from) / step).round() as usize;
        (0..=n).map(|k| from + step * k as f64).collect()
    }

    /// A full web with no symmetry, values a smooth function of (γ, C).
    fn asymmetric(f: impl Fn(f64, f64) -> f64) -> Web {
        let gamma = steps(0.0, 180.0, 5.0);
        let planes = steps(0.0, 345.0, 15.0)
            .into_iter()
            .map(|c| (c, gamma.iter().map(|&g| f(g, c)).collect()))
            .collect();
        Web::expanded(gamma, planes, Symmetry::None)
    }

    #[test]
    fn the_flux_is_the_exact_integral_of_the_interpolant() {
        let web = asymmetric(|g, c| 100.0 + 50.0 * (g / 30.0).sin() + 20.0 * c.to_radians().cos());
        // Midpoint rule on a grid 8× finer than the web's cells, in both
        // directions: each sub-cell's error is second order in its size, so
        // the sum converges to the closed form as 1/64 of the web's own
        // midpoint error; 1e-5 relative is far above that and far below a
        // wrong weight (a cell of 5° × 15° is 0.1 % of the sphere).
        let (ng, nc) = (36 * 8 * 4, 24 * 8 * 4);
        let (dg, dc) = (PI / ng as f64, 2.0 * PI / nc as f64);
        let mut numeric = 0.0;
        for i in 0..ng {
            let g = (i as f64 + 0.5) * dg;
            for j in 0..nc {
                let c = (j as f64 + 0.5) * dc;
                numeric += web.candela(g.to_degrees(), c.to_degrees()) * g.sin() * dg * dc;
            }
        }
        let closed = web.flux();
        assert!(
            ((numeric - closed) / closed).abs() < 1e-5,
            "{numeric} vs {closed}"
        );
    }

    #[test]
    fn an_isotropic_web_has_flux_four_pi_i_and_is_exact_everywhere() {
        let gamma = steps(0.0, 180.0, 22.5);
        let web = Web::expanded(
            gamma.clone(),
            vec![(0.0, vec![7.25; gamma.len()])],
            Symmetry::Rotational,
        );
        assert!((web.flux() - 4.0 * PI * 7.25).abs() < 1e-12 * 4.0 * PI * 7.25);
        let mut checked = 0;
        for g in 0..=180 {
            for c in (0..360).step_by(7) {
                assert_eq!(
                    web.candela(g as f64 + 0.3 * (g < 180) as u8 as f64, c as f64),
                    7.25
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 181 * 52);
    }

    #[test]
    fn no_light_outside_the_given_gamma_range() {
        let gamma = steps(0.0, 90.0, 10.0);
        let web = Web::expanded(
            gamma.clone(),
            vec![(0.0, vec![10.0; gamma.len()])],
            Symmetry::Rotational,
        );
        assert_eq!(web.candela(90.0, 0.0), 10.0);
        assert_eq!(web.candela(90.001, 0.0), 0.0);
        assert!((web.flux() - 2.0 * PI * 10.0).abs() < 1e-9);
    }

    #[test]
    fn the_symmetric_forms_expand_to_the_full_web() {
        // A pattern with both mirror symmetries, given four ways.
        let f = |g: f64, c: f64| {
            10.0 + g / 10.0
                + 5.0 * (2.0 * c.to_radians()).cos().abs()
                + c.to_radians().cos().powi(2)
        };
        let gamma = steps(0.0, 180.0, 10.0);
        let planes = |from: f64, to: f64| -> Vec<(f64, Vec<f64>)> {
            steps(from, to, 15.0)
                .into_iter()
                .map(|c| (c, gamma.iter().map(|&g| f(g, c)).collect()))
                .collect()
        };
        let full = Web::expanded(gamma.clone(), planes(0.0, 360.0), Symmetry::None);
        let mut cases = 0;
        for (sym, from, to) in [
            (Symmetry::Quadrant, 0.0, 90.0),
            (Symmetry::AboutC0C180, 0.0, 180.0),
            (Symmetry::AboutC90C270, 90.0, 270.0),
            (Symmetry::None, 0.0, 345.0),
        ] {
            let web = Web::expanded(gamma.clone(), planes(from, to), sym);
            assert_eq!(web.c(), full.c(), "{sym:?}");
            // The values are computed the same way from the same angles: equal to rounding.
            for (a, b) in web.cd.iter().zip(&full.cd) {
                assert!((a - b).abs() < 1e-12, "{sym:?}: {a} vs {b}");
            }
            cases += 1;
        }
        assert_eq!(cases, 4);
    }

    #[test]
    fn interpolation_is_periodic_and_continuous_across_c_360() {
        let web = asymmetric(|g, c| g + 3.0 * c.to_radians().sin() + 1.0);
        for g in [0.0, 33.0, 90.0, 179.0] {
            let below = web.candela(g, 359.999_999);
            let above = web.candela(g, 0.000_001);
            assert!((below - above).abs() < 1e-5, "{g}: {below} vs {above}");
            assert_eq!(web.candela(g, 370.0), web.candela(g, 10.0));
            assert_eq!(web.candela(g, -10.0), web.candela(g, 350.0));
        }
    }
}
