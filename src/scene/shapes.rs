//! Built-in shapes: quads, polygons and boxes written directly in the scene file.

use super::Face;
use super::desc::ShapeDesc;
use crate::error::{Error, Result};
use glam::Vec3;

/// The faces of a built-in shape, in object space.
pub(super) fn faces(shape: &ShapeDesc, material: usize, who: &str) -> Result<Vec<Face>> {
    let face = |vs: Vec<Vec3>| Face {
        vertices: vs,
        material,
    };
    Ok(match shape {
        ShapeDesc::Quad(c) => {
            if c.len() != 4 {
                return Err(Error::invalid(
                    who,
                    format!(
                        "a Quad has 4 corners, got {} (use Polygon for others)",
                        c.len()
                    ),
                ));
            }
            vec![face(c.iter().map(|&p| p.into()).collect())]
        }
        ShapeDesc::Polygon(vs) => {
            if vs.len() < 3 {
                return Err(Error::invalid(
                    who,
                    format!("a polygon needs at least 3 vertices, got {}", vs.len()),
                ));
            }
            vec![face(vs.iter().map(|&p| p.into()).collect())]
        }
        ShapeDesc::Box { min, max, inward } => {
            let (lo, hi) = (Vec3::from(*min), Vec3::from(*max));
            if !(lo.cmplt(hi).all()) {
                return Err(Error::invalid(
                    who,
                    format!("box min {lo} must be below max {hi} on every axis"),
                ));
            }
            box_faces(lo, hi, *inward).into_iter().map(face).collect()
        }
        ShapeDesc::Obj(_) => unreachable!("OBJ shapes are loaded by scene::obj"),
    })
}

/// Six quads of an axis-aligned box, counter-clockwise seen from outside
/// (or from inside when `inward`).
fn box_faces(lo: Vec3, hi: Vec3, inward: bool) -> Vec<Vec<Vec3>> {
    let c = |x: bool, y: bool, z: bool| {
        Vec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    // Outward-facing, counter-clockwise seen from outside.
    let mut quads = vec![
        vec![
            c(false, false, false),
            c(false, false, true),
            c(false, true, true),
            c(false, true, false),
        ], // -x
        vec![
            c(true, false, false),
            c(true, true, false),
            c(true, true, true),
            c(true, false, true),
        ], // +x
        vec![
            c(false, false, false),
            c(true, false, false),
            c(true, false, true),
            c(false, false, true),
        ], // -y
        vec![
            c(false, true, false),
            c(false, true, true),
            c(true, true, true),
            c(true, true, false),
        ], // +y
        vec![
            c(false, false, false),
            c(false, true, false),
            c(true, true, false),
            c(true, false, false),
        ], // -z
        vec![
            c(false, false, true),
            c(true, false, true),
            c(true, true, true),
            c(false, true, true),
        ], // +z
    ];
    if inward {
        for q in &mut quads {
            q.reverse();
        }
    }
    quads
}

#[cfg(test)]
mod tests {
    use super::*;

    fn newell(vs: &[Vec3]) -> Vec3 {
        (0..vs.len())
            .map(|i| vs[i].cross(vs[(i + 1) % vs.len()]))
            .sum::<Vec3>()
    }

    #[test]
    fn box_faces_point_outwards_or_inwards() {
        let (lo, hi) = (Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0));
        let centre = 0.5 * (lo + hi);
        for inward in [false, true] {
            for q in box_faces(lo, hi, inward) {
                let n = newell(&q);
                let mid = q.iter().sum::<Vec3>() / 4.0;
                let out = (mid - centre).dot(n) > 0.0;
                assert_eq!(out, !inward);
            }
        }
    }
}
