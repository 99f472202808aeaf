//! From an input face to planar pieces: clean-up, planarity and splitting.
//!
//! The rules, in order (each repair is reported as a warning naming the face):
//! 1. consecutive vertices closer than the scene tolerance are merged;
//! 2. vertices on a straight line between their neighbours are dropped;
//! 3. a face with fewer than 3 vertices left, or with (near) zero area, is skipped;
//! 4. a triangle is one piece; a convex quad whose vertices lie within
//!    [`PLANARITY_TOLERANCE`] of their best plane is one (bilinear) piece;
//! 5. any other quad is split into two triangles (the concave vertex's diagonal, or
//!    the shorter one when it is non-planar), any polygon of 5 or more vertices is
//!    ear-clipped into triangles. All pieces of a face stay one patch.

use glam::Vec3;

/// Largest distance of a quad's vertex from its mean plane, as a fraction of the
/// quad's longer diagonal, for it to be kept as one bilinear piece. The Cornell box
/// walls are out of plane by at most 0.4 % (3 mm over 780 mm): a normal error
/// below 0.5°, accepted knowingly.
pub const PLANARITY_TOLERANCE: f32 = 1e-2;

/// A planar piece: corners p00, p10, p11, p01 of a bilinear quad; a triangle
/// (a, b, c) is stored collapsed as (a, b, c, c).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceShape {
    /// Corners p00, p10, p11, p01.
    pub corners: [Vec3; 4],
    /// Whether p11 == p01 (a triangle).
    pub triangle: bool,
}

impl PieceShape {
    /// The same piece wound the other way, for the back of a two-sided face.
    /// A quad is transposed (p00 p01 p11 p10) and a triangle mirrored (p10 p00
    /// p01 p11, so p11 == p01 stays its apex): either way its triangles
    /// (p00 p10 p11 and p00 p11 p01) are the original's, vertex for vertex, in
    /// the opposite order, so the twins coincide exactly in every ray caster.
    pub fn reversed(&self) -> Self {
        let [p00, p10, p11, p01] = self.corners;
        let corners = if self.triangle {
            [p10, p00, p01, p11]
        } else {
            [p00, p01, p11, p10]
        };
        Self {
            corners,
            triangle: self.triangle,
        }
    }
}

/// Outcome of cleaning one face.
#[derive(Debug, Default)]
pub struct CleanFace {
    /// The planar pieces; empty when the face was skipped.
    pub pieces: Vec<PieceShape>,
    /// What was repaired or why the face was skipped.
    pub notes: Vec<String>,
    /// Whether the face was skipped altogether.
    pub skipped: bool,
}

/// Newell's normal (length = twice the polygon's area).
pub fn newell(vs: &[Vec3]) -> Vec3 {
    let n = vs.len();
    (0..n)
        .map(|i| {
            let (a, b) = (vs[i], vs[(i + 1) % n]);
            Vec3::new(
                (a.y - b.y) * (a.z + b.z),
                (a.z - b.z) * (a.x + b.x),
                (a.x - b.x) * (a.y + b.y),
            )
        })
        .sum()
}

/// Cleans a face and cuts it into planar pieces. `tolerance` is the scene's
/// length tolerance in metres (a small fraction of its size).
pub fn clean(input: &[Vec3], tolerance: f32) -> CleanFace {
    let mut out = CleanFace::default();
    // 1. merge repeated vertices (including last == first).
    let mut vs: Vec<Vec3> = Vec::with_capacity(input.len());
    for &v in input {
        if vs.last().is_none_or(|&l: &Vec3| l.distance(v) > tolerance) {
            vs.push(v);
        }
    }
    while vs.len() > 1 && vs[0].distance(*vs.last().unwrap()) <= tolerance {
        vs.pop();
    }
    if vs.len() < input.len() {
        out.notes.push(format!(
            "{} repeated vertices merged",
            input.len() - vs.len()
        ));
    }
    // 2. drop collinear vertices.
    let before = vs.len();
    let mut i = 0;
    while vs.len() >= 3 && i < vs.len() {
        let n = vs.len();
        let (a, b, c) = (vs[(i + n - 1) % n], vs[i], vs[(i + 1) % n]);
        let cross = (b - a).cross(c - b).length();
        if cross <= 1e-6 * (b - a).length() * (c - b).length() + tolerance * tolerance {
            vs.remove(i);
            i = 0;
        } else {
            i += 1;
        }
    }
    if vs.len() < before {
        out.notes
            .push(format!("{} collinear vertices dropped", before - vs.len()));
    }
    // 3. degenerate?
    let normal = newell(&vs);
    let area = 0.5 * normal.length();
    if vs.len() < 3 || area.is_nan() || area <= tolerance * tolerance {
        out.notes
            .push("degenerate (fewer than 3 distinct vertices or zero area): skipped".into());
        out.skipped = true;
        return out;
    }
    let n_hat = normal / normal.length();
    match vs.len() {
        3 => out.pieces.push(triangle(vs[0], vs[1], vs[2])),
        4 => {
            let centre = vs.iter().sum::<Vec3>() / 4.0;
            let deviation = vs
                .iter()
                .map(|v| (*v - centre).dot(n_hat).abs())
                .fold(0.0, f32::max);
            let diagonal = vs[0].distance(vs[2]).max(vs[1].distance(vs[3]));
            let reflex = (0..4).find(|&i| {
                let (a, b, c) = (vs[(i + 3) % 4], vs[i], vs[(i + 1) % 4]);
                (b - a).cross(c - b).dot(n_hat) <= 0.0
            });
            let planar = deviation <= PLANARITY_TOLERANCE * diagonal;
            match (planar, reflex) {
                (true, None) => out.pieces.push(PieceShape {
                    corners: [vs[0], vs[1], vs[2], vs[3]],
                    triangle: false,
                }),
                (_, Some(r)) => {
                    out.notes
                        .push("concave quad split into two triangles".into());
                    let k = r % 2;
                    split_quad(&vs, k, &mut out.pieces);
                }
                (false, None) => {
                    out.notes.push(format!(
                        "non-planar quad ({:.3} % of its diagonal out of plane) split into two triangles",
                        100.0 * deviation / diagonal
                    ));
                    let k = if vs[0].distance(vs[2]) <= vs[1].distance(vs[3]) {
                        0
                    } else {
                        1
                    };
                    split_quad(&vs, k, &mut out.pieces);
                }
            }
        }
        _ => {
            for [a, b, c] in ear_clip(&vs, n_hat) {
                out.pieces.push(triangle(a, b, c));
            }
            out.notes.push(format!(
                "{}-gon cut into {} triangle pieces",
                vs.len(),
                out.pieces.len()
            ));
        }
    }
    out
}

/// Splits a quad along the diagonal from vertex `k` (0 or 1) to `k + 2`.
fn split_quad(vs: &[Vec3], k: usize, pieces: &mut Vec<PieceShape>) {
    let v = |i: usize| vs[(k + i) % 4];
    pieces.push(triangle(v(0), v(1), v(2)));
    pieces.push(triangle(v(0), v(2), v(3)));
}

/// A triangle piece whose first edge (p00 → p10) is its longest, so that the
/// collapsed edge p11 = p01 sits at the apex opposite it and elements stay fat.
fn triangle(a: Vec3, b: Vec3, c: Vec3) -> PieceShape {
    let edges = [a.distance(b), b.distance(c), c.distance(a)];
    let (p, q, r) = if edges[0] >= edges[1] && edges[0] >= edges[2] {
        (a, b, c)
    } else if edges[1] >= edges[2] {
        (b, c, a)
    } else {
        (c, a, b)
    };
    PieceShape {
        corners: [p, q, r, r],
        triangle: true,
    }
}

/// Ear clipping of a simple polygon with normal `n`.
fn ear_clip(vs: &[Vec3], n: Vec3) -> Vec<[Vec3; 3]> {
    let mut idx: Vec<usize> = (0..vs.len()).collect();
    let mut tris = Vec::new();
    let inside = |p: Vec3, a: Vec3, b: Vec3, c: Vec3| {
        (b - a).cross(p - a).dot(n) >= 0.0
            && (c - b).cross(p - b).dot(n) >= 0.0
            && (a - c).cross(p - c).dot(n) >= 0.0
    };
    let mut guard = 0;
    while idx.len() > 3 && guard < 10 * vs.len() * vs.len() {
        guard += 1;
        let m = idx.len();
        let mut clipped = false;
        for i in 0..m {
            let (ia, ib, ic) = (idx[(i + m - 1) % m], idx[i], idx[(i + 1) % m]);
            let (a, b, c) = (vs[ia], vs[ib], vs[ic]);
            if (b - a).cross(c - b).dot(n) <= 0.0 {
                continue; // reflex corner
            }
            let blocked = idx
                .iter()
                .filter(|&&j| j != ia && j != ib && j != ic)
                .any(|&j| inside(vs[j], a, b, c));
            if !blocked {
                tris.push([a, b, c]);
                idx.remove(i);
                clipped = true;
                break;
            }
        }
        if !clipped {
            break; // not simple: fall back to a fan for what is left
        }
    }
    for k in 1..idx.len().saturating_sub(1) {
        tris.push([vs[idx[0]], vs[idx[k]], vs[idx[k + 1]]]);
    }
    tris
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f32, y: f32, z: f32) -> Vec3 {
        Vec3::new(x, y, z)
    }

    #[test]
    fn planar_quad_stays_whole() {
        let f = clean(
            &[v(0., 0., 0.), v(1., 0., 0.), v(1., 1., 0.), v(0., 1., 0.)],
            1e-6,
        );
        assert_eq!(f.pieces.len(), 1);
        assert!(!f.pieces[0].triangle);
        assert!(f.notes.is_empty());
    }

    #[test]
    fn non_planar_quad_is_split_and_reported() {
        let f = clean(
            &[v(0., 0., 0.), v(1., 0., 0.), v(1., 1., 0.2), v(0., 1., 0.)],
            1e-6,
        );
        assert_eq!(f.pieces.len(), 2);
        assert!(f.notes[0].contains("non-planar"));
    }

    #[test]
    fn zero_area_and_repeated_vertices() {
        let f = clean(&[v(0., 0., 0.), v(1., 0., 0.), v(2., 0., 0.)], 1e-6);
        assert!(f.skipped);
        let f = clean(
            &[v(0., 0., 0.), v(0., 0., 0.), v(1., 0., 0.), v(0., 1., 0.)],
            1e-6,
        );
        assert_eq!(f.pieces.len(), 1);
        assert!(f.pieces[0].triangle);
        assert!(f.notes[0].contains("repeated"));
    }

    #[test]
    fn pentagon_area_is_kept_by_ear_clipping() {
        // An L-shaped (concave) hexagon of area 3.
        let poly = [
            v(0., 0., 0.),
            v(2., 0., 0.),
            v(2., 1., 0.),
            v(1., 1., 0.),
            v(1., 2., 0.),
            v(0., 2., 0.),
        ];
        let f = clean(&poly, 1e-6);
        let area: f32 = f
            .pieces
            .iter()
            .map(|p| {
                0.5 * (p.corners[1] - p.corners[0])
                    .cross(p.corners[2] - p.corners[0])
                    .length()
            })
            .sum();
        assert!((area - 3.0).abs() < 1e-5, "{area}");
        for p in &f.pieces {
            let n = (p.corners[1] - p.corners[0]).cross(p.corners[2] - p.corners[0]);
            assert!(n.z > 0.0, "winding kept");
        }
    }
}
