//! Saved solutions (`solve --save`, `render --solution`): solve once, look from
//! anywhere.
//!
//! A radiosity solution is view-independent, so it can be kept and re-rendered
//! with another camera, resolution or metering. The file stores exactly what a
//! [`Solution`] holds, bit for bit, so a re-render is identical to the direct one.
//! It does not store the mesh, only how adaptive meshing split it: the scene is
//! meshed again (deterministically), the recorded splits are applied, and the
//! file's fingerprint of the mesh it was solved on — vertex, element and patch
//! counts, a hash of the vertex positions and one of the patches' materials
//! and the point lights and the sky (none of either: the materials'
//! hash alone, as before lights) —
//! must match, or the values would land on the wrong vertices. Refinement
//! statistics ([`crate::refine::RefinementStats`]) are not kept.
//!
//! Layout, all little-endian:
//!
//! | bytes | content |
//! | --- | --- |
//! | 8 | magic `DIFFUSOL` |
//! | 4 | format version (u32, [`VERSION`]) |
//! | 4 | reserved, 0 |
//! | 8 × 5 | fingerprint: vertices, elements, patches, position hash, material hash (u64) |
//! | 8 | S: number of split flags (u64; 0 for a uniform mesh) |
//! | S | split flags (u8, 0 or 1): every quadtree cell in pre-order, piece by piece and base cell by base cell in row order, 1 if it is split |
//! | 4 | G: number of light groups (u32, ≥ 1) |
//! | G × (4 + n) | each group's name: its length n in bytes (u32), then UTF-8, in the scene's order (sorted) |
//!
//! Then, G times, one group's solution with only its lights on (with one
//! group, the solution):
//!
//! | bytes | content |
//! | --- | --- |
//! | 12 | ambient irradiance, W·m⁻² (3 × f32) |
//! | 8 + 8 + 8 + 1 | shots (u64), rays (u64), unshot fraction (f64), stop reason (u8) |
//! | 8 × 15 + 8 | emitted, absorbed, unshot, lost and sky power, W (5 × 3 × f64); solve seconds (f64) |
//! | 12 × vertices | irradiance E, W·m⁻² (3 × f32 each) |
//! | 12 × vertices | unshot irradiance ΔE, W·m⁻² (3 × f32 each) |
//! | patches | emission pending (u8, 0 or 1 each) |
//!
//! And last:
//!
//! | bytes | content |
//! | --- | --- |
//! | 8 | FNV-1a 64 of every byte before it |
//!
//! Version 3 (before light groups) is the same without G and the names: one
//! solution. It is still read, for a scene of one light group; the
//! fingerprint hashes the groups only when there are several, so such a
//! scene's fingerprint is what version 3 stored.
//!
//! FNV-1a is a dozen lines and catches every single-byte change for certain
//! (each step is a bijection of the state), which is what a checksum against
//! truncation and stray edits needs; the file is not defended against malice.

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::mesh::quadtree::NO_CHILDREN;
use crate::output_file;
use crate::solve::{Solution, SolveStats, StopReason};
use glam::Vec3;
use std::path::Path;

/// The first eight bytes of every solution file.
pub const MAGIC: [u8; 8] = *b"DIFFUSOL";
/// The layout version this build writes (it reads [`VERSION_BEFORE_GROUPS`] too).
pub const VERSION: u32 = 4;
/// The last layout without light groups: one solution, no group names.
pub const VERSION_BEFORE_GROUPS: u32 = 3;
/// Magic, version, reserved word, fingerprint and split flag count.
const HEADER: usize = 8 + 4 + 4 + 8 * 5 + 8;
/// Ambient and stats: the fixed-size part of the payload.
const FIXED: usize = 12 + 8 + 8 + 8 + 1 + 8 * 15 + 8;
const CHECKSUM: usize = 8;

/// What identifies the mesh a solution belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fingerprint {
    /// Number of vertices.
    pub vertices: u64,
    /// Number of elements.
    pub elements: u64,
    /// Number of patches.
    pub patches: u64,
    /// FNV-1a 64 of the vertex positions' f32 bits.
    pub positions: u64,
    /// FNV-1a 64 of each patch's material index, reflectance and emission bits.
    pub materials: u64,
}

impl Fingerprint {
    /// The fingerprint of a mesh.
    pub fn of(mesh: &Mesh) -> Self {
        let mut positions = Fnv1a::new();
        for v in &mesh.vertices {
            for c in v.position.to_array() {
                positions.write(&c.to_le_bytes());
            }
        }
        let mut materials = Fnv1a::new();
        for p in &mesh.patches {
            materials.write(&p.material.to_le_bytes());
            for c in p
                .reflectance
                .to_array()
                .into_iter()
                .chain(p.emission.to_array())
            {
                materials.write(&c.to_le_bytes());
            }
        }
        // A scene without lights hashes as files written before lights did.
        for l in &mesh.point_lights {
            let cone = l.spot.map_or([0.0; 5], |c| {
                [
                    c.direction.x,
                    c.direction.y,
                    c.direction.z,
                    c.cos_inner,
                    c.cos_outer,
                ]
            });
            for c in l
                .position
                .to_array()
                .into_iter()
                .chain(l.intensity.to_array())
                .chain(cone)
                .chain(l.luminaire.iter().flat_map(|m| m.fingerprint()))
            {
                materials.write(&c.to_le_bytes());
            }
        }
        // The sky lights the vertices and reads the final gather's misses: a
        // solution belongs to its sky.
        if let Some(sky) = &mesh.sky {
            let (tag, radiance) = sky.key();
            materials.write(&[tag]);
            for c in radiance.to_array() {
                materials.write(&c.to_le_bytes());
            }
        }
        // Which light is in which group decides what each stored solution
        // lit; one group hashes as files before groups did.
        let groups = &mesh.light_groups;
        if groups.len() > 1 {
            for name in &groups.names {
                materials.write(&(name.len() as u32).to_le_bytes());
                materials.write(name.as_bytes());
            }
            for p in &mesh.patches {
                materials.write(&groups.face(p.object, p.material).to_le_bytes());
            }
            for i in 0..mesh.point_lights.len() {
                materials.write(&groups.point_light(i).to_le_bytes());
            }
            materials.write(&groups.sky().to_le_bytes());
        }
        Self {
            vertices: mesh.vertices.len() as u64,
            elements: mesh.elements.len() as u64,
            patches: mesh.patches.len() as u64,
            positions: positions.finish(),
            materials: materials.finish(),
        }
    }

    /// Why a solution with this fingerprint does not fit `mesh`'s, if it does not.
    fn mismatch(&self, mesh: &Fingerprint) -> Option<String> {
        let count = |what: &str, file: u64, now: u64| {
            (file != now)
                .then(|| format!("it was solved on {file} {what}, the scene now has {now}"))
        };
        count("vertices", self.vertices, mesh.vertices)
            .or_else(|| count("elements", self.elements, mesh.elements))
            .or_else(|| count("patches", self.patches, mesh.patches))
            .or_else(|| {
                (self.positions != mesh.positions)
                    .then(|| "the vertex positions differ from the scene's".to_owned())
            })
            .or_else(|| {
                (self.materials != mesh.materials).then(|| {
                    "the surfaces' materials or the lights (or the sky, or the light groups) differ from the scene's"
                        .to_owned()
                })
            })
    }
}

/// The file's bytes for `solutions` on `mesh`: one per light group of
/// `mesh.light_groups`, in its order (with one group, the solution).
pub fn encode(mesh: &Mesh, solutions: &[&Solution]) -> Vec<u8> {
    assert_eq!(
        solutions.len(),
        mesh.light_groups.len(),
        "one solution per light group"
    );
    let f = Fingerprint::of(mesh);
    let n = mesh.vertices.len();
    let per_group = FIXED + 24 * n + mesh.patches.len();
    let mut out = Vec::with_capacity(HEADER + 4 + solutions.len() * (per_group + 16) + CHECKSUM);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    for x in [f.vertices, f.elements, f.patches, f.positions, f.materials] {
        out.extend_from_slice(&x.to_le_bytes());
    }
    let flags = split_flags(mesh);
    out.extend_from_slice(&(flags.len() as u64).to_le_bytes());
    out.extend_from_slice(&flags);
    out.extend_from_slice(&(solutions.len() as u32).to_le_bytes());
    for name in &mesh.light_groups.names {
        out.extend_from_slice(&(name.len() as u32).to_le_bytes());
        out.extend_from_slice(name.as_bytes());
    }
    for solution in solutions {
        encode_solution(&mut out, solution);
    }
    let sum = Fnv1a::hash(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// One solution's part of the file (the second table of the module docs).
fn encode_solution(out: &mut Vec<u8>, solution: &Solution) {
    let put_vec3 = |out: &mut Vec<u8>, v: Vec3| {
        for c in v.to_array() {
            out.extend_from_slice(&c.to_le_bytes());
        }
    };
    put_vec3(out, solution.ambient);
    let s = &solution.stats;
    out.extend_from_slice(&(s.shots as u64).to_le_bytes());
    out.extend_from_slice(&s.rays.to_le_bytes());
    out.extend_from_slice(&s.unshot_fraction.to_le_bytes());
    out.push(match s.stop_reason {
        StopReason::Converged => 0,
        StopReason::ShotLimit => 1,
        StopReason::Interrupted => 2,
    });
    for power in [
        s.emitted_power,
        s.absorbed_power,
        s.unshot_power,
        s.lost_power,
        s.sky_power,
    ] {
        for c in power {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    out.extend_from_slice(&s.seconds.to_le_bytes());
    for &e in solution.irradiance.iter().chain(&solution.unshot) {
        put_vec3(out, e);
    }
    out.extend(solution.emission_pending.iter().map(|&p| p as u8));
}

/// The quadtree cells in pre-order, 1 where split; empty when nothing is.
fn split_flags(mesh: &Mesh) -> Vec<u8> {
    fn walk(mesh: &Mesh, c: u32, out: &mut Vec<u8>) {
        let children = mesh.cells[c as usize].children;
        out.push((children != NO_CHILDREN) as u8);
        if children != NO_CHILDREN {
            for k in 0..4 {
                walk(mesh, children + k, out);
            }
        }
    }
    if mesh.cells.iter().all(|c| c.children == NO_CHILDREN) {
        return Vec::new();
    }
    let mut out = Vec::new();
    for piece in &mesh.pieces {
        for c in piece.first_cell..piece.first_cell + piece.nu * piece.nv {
            walk(mesh, c, &mut out);
        }
    }
    out
}

/// Splits a freshly built mesh as `flags` ([`split_flags`]) record.
fn apply_split_flags(mesh: &mut Mesh, flags: &[u8]) -> std::result::Result<(), String> {
    fn walk(
        mesh: &mut Mesh,
        piece: u32,
        level: u8,
        (i, j): (u32, u32),
        flags: &[u8],
        at: &mut usize,
    ) -> std::result::Result<(), String> {
        let Some(&flag) = flags.get(*at) else {
            return Err("its recorded refinement ends early".into());
        };
        *at += 1;
        let c = mesh
            .cell_at(piece, level, i as i64, j as i64)
            .ok_or("its recorded refinement does not fit the scene's elements")?;
        match flag {
            0 if mesh.cells[c as usize].children == NO_CHILDREN => Ok(()),
            0 => Err("its recorded refinement does not fit the scene's elements".into()),
            1 => {
                if mesh.cells[c as usize].children == NO_CHILDREN
                    && mesh.split_cell(piece, level, i, j) == 0
                {
                    return Err("its recorded refinement splits past the deepest level".into());
                }
                for k in 0..4 {
                    let (dx, dy) = (k & 1, k >> 1);
                    walk(mesh, piece, level + 1, (2 * i + dx, 2 * j + dy), flags, at)?;
                }
                Ok(())
            }
            other => Err(format!("a split flag is {other}, not 0 or 1")),
        }
    }
    if flags.is_empty() {
        return Ok(());
    }
    let mut at = 0;
    for p in 0..mesh.pieces.len() {
        let (nu, nv) = (mesh.pieces[p].nu, mesh.pieces[p].nv);
        for j in 0..nv {
            for i in 0..nu {
                walk(mesh, p as u32, 0, (i, j), flags, &mut at)?;
            }
        }
    }
    if at != flags.len() {
        return Err(format!(
            "its recorded refinement has {} flags left over",
            flags.len() - at
        ));
    }
    mesh.assemble();
    Ok(())
}

/// Reads the solutions from the file's bytes, one per light group, checking
/// them against `mesh` (the scene's mesh before refinement), and returns them
/// with the mesh refined as it was when solved. `path` only names the file in
/// errors.
pub fn decode(bytes: &[u8], mesh: Mesh, path: &Path) -> Result<(Mesh, Vec<Solution>)> {
    let bad = |message: String| Error::SolutionFile {
        path: path.to_owned(),
        message,
    };
    let len = bytes.len();
    if len < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
        if len < MAGIC.len() && MAGIC.starts_with(bytes) {
            return Err(bad(format!("truncated: only {len} bytes")));
        }
        return Err(bad(
            "not a diffusor solution file (it does not start with DIFFUSOL)".into(),
        ));
    }
    if len < HEADER + CHECKSUM {
        return Err(bad(format!(
            "truncated: {len} bytes, shorter than the {} of an empty solution's header",
            HEADER + CHECKSUM
        )));
    }
    let mut r = Reader {
        bytes,
        at: MAGIC.len(),
    };
    let version = r.u32();
    if version != VERSION && version != VERSION_BEFORE_GROUPS {
        return Err(bad(format!(
            "format version {version}; this diffusor reads versions {VERSION_BEFORE_GROUPS} and {VERSION} (solve the scene again)"
        )));
    }
    r.u32(); // reserved
    let file = Fingerprint {
        vertices: r.u64(),
        elements: r.u64(),
        patches: r.u64(),
        positions: r.u64(),
        materials: r.u64(),
    };
    let flag_count = r.u64();
    // The group names, where the bytes hold them (`None`: they run past the
    // end); in u128 so that no corrupted count can overflow.
    let groups_at = HEADER as u128 + flag_count as u128;
    let names = if version == VERSION {
        group_names(bytes, groups_at)
    } else {
        Some((Vec::new(), groups_at))
    };
    let per_group = FIXED as u128 + 24 * file.vertices as u128 + file.patches as u128;
    // The length the header promises.
    let expected = names
        .as_ref()
        .map(|(n, end)| end + per_group * n.len().max(1) as u128 + CHECKSUM as u128);
    let stored = u64::from_le_bytes(bytes[len - CHECKSUM..].try_into().expect("8 bytes"));
    let checksum_ok = Fnv1a::hash(&bytes[..len - CHECKSUM]) == stored;
    if !checksum_ok {
        return Err(bad(match expected {
            Some(e) if (len as u128) >= e => {
                "corrupted: the checksum does not match the contents".into()
            }
            Some(e) => format!("truncated: {len} bytes of the {e} its header promises"),
            None => format!("truncated: {len} bytes, its light groups' names run past the end"),
        }));
    }
    let (names, groups_end) =
        names.ok_or_else(|| bad("malformed: its light groups' names run past the end".into()))?;
    let expected = expected.expect("known with the names");
    if len as u128 != expected {
        return Err(bad(format!(
            "malformed: {len} bytes where its header promises {expected}"
        )));
    }
    if version == VERSION && names.is_empty() {
        return Err(bad("malformed: it holds no light group".into()));
    }
    let names = names
        .into_iter()
        .map(String::from_utf8)
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|_| bad("malformed: a light group's name is not UTF-8".into()))?;
    let flags = r.slice(flag_count as usize);
    let mut mesh = mesh;
    // The checksum held, so flags that do not fit come from another mesh.
    apply_split_flags(&mut mesh, flags).map_err(|why| {
        bad(format!(
            "does not belong to this scene's mesh: {why}. The scene (or --element-size) changed since it was saved; solve again"
        ))
    })?;
    let scene_groups = &mesh.light_groups.names;
    if version == VERSION_BEFORE_GROUPS && scene_groups.len() > 1 {
        return Err(bad(format!(
            "was saved before light groups (format version {version}), with every light on; the scene has the light groups {}: solve it again",
            mesh.light_groups.listed()
        )));
    }
    if version == VERSION && &names != scene_groups {
        return Err(bad(format!(
            "was solved for the light groups {}; the scene now has {}: solve it again",
            names.join(", "),
            mesh.light_groups.listed()
        )));
    }
    if let Some(why) = file.mismatch(&Fingerprint::of(&mesh)) {
        return Err(bad(format!(
            "does not belong to this scene's mesh: {why}. The scene (or --element-size) changed since it was saved; solve again"
        )));
    }
    r.at = groups_end as usize;
    let solutions = (0..scene_groups.len())
        .map(|_| decode_solution(&mut r, &file, &bad))
        .collect::<Result<Vec<_>>>()?;
    Ok((mesh, solutions))
}

/// The group names of a version-4 file whose group count sits at byte `at`,
/// and where they end; `None` when they run past the end of `bytes`.
fn group_names(bytes: &[u8], at: u128) -> Option<(Vec<Vec<u8>>, u128)> {
    let word = |at: u128| -> Option<u32> {
        let at = usize::try_from(at).ok()?;
        Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
    };
    let count = word(at)?;
    let mut at = at + 4;
    let mut names = Vec::new();
    for _ in 0..count {
        let n = word(at)? as u128;
        let start = usize::try_from(at + 4).ok()?;
        let end = usize::try_from(at + 4 + n).ok()?;
        names.push(bytes.get(start..end)?.to_vec());
        at += 4 + n;
    }
    Some((names, at))
}

/// One group's solution, read at `r` (whose length was checked).
fn decode_solution(
    r: &mut Reader,
    file: &Fingerprint,
    bad: &impl Fn(String) -> Error,
) -> Result<Solution> {
    let ambient = r.vec3();
    let shots = r.u64();
    let rays = r.u64();
    let unshot_fraction = r.f64();
    let stop_reason = match r.u8() {
        0 => StopReason::Converged,
        1 => StopReason::ShotLimit,
        2 => StopReason::Interrupted,
        other => return Err(bad(format!("malformed: unknown stop reason {other}"))),
    };
    let mut power = [[0.0f64; 3]; 5];
    for p in &mut power {
        *p = [r.f64(), r.f64(), r.f64()];
    }
    let seconds = r.f64();
    let n = file.vertices as usize;
    let irradiance: Vec<Vec3> = (0..n).map(|_| r.vec3()).collect();
    let unshot: Vec<Vec3> = (0..n).map(|_| r.vec3()).collect();
    let mut emission_pending = Vec::with_capacity(file.patches as usize);
    for i in 0..file.patches {
        emission_pending.push(match r.u8() {
            0 => false,
            1 => true,
            other => {
                return Err(bad(format!(
                    "malformed: patch {i}'s emission flag is {other}, not 0 or 1"
                )));
            }
        });
    }
    let finite = ambient.is_finite()
        && irradiance.iter().chain(&unshot).all(|v| v.is_finite())
        && unshot_fraction.is_finite();
    if !finite {
        return Err(bad("malformed: it holds non-finite irradiance".into()));
    }
    Ok(Solution {
        irradiance,
        unshot,
        emission_pending,
        ambient,
        stats: SolveStats {
            shots: shots as usize,
            rays,
            unshot_fraction,
            stop_reason,
            emitted_power: power[0],
            absorbed_power: power[1],
            unshot_power: power[2],
            lost_power: power[3],
            sky_power: power[4],
            seconds,
        },
    })
}

/// Saves `solutions` (solved on `mesh`, one per light group) to `path`,
/// atomically.
pub fn save(path: &Path, mesh: &Mesh, solutions: &[&Solution]) -> Result<()> {
    output_file::write_atomically(path, &encode(mesh, solutions))
}

/// Loads the solutions saved at `path` (one per light group), checking that
/// they belong to `mesh` (the scene's unrefined mesh); returns the mesh as
/// refined for them, and them.
pub fn load(path: &Path, mesh: Mesh) -> Result<(Mesh, Vec<Solution>)> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    decode(&bytes, mesh, path)
}

/// Reads little-endian values from a buffer whose length was checked beforehand.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn slice(&mut self, n: usize) -> &'a [u8] {
        let out = &self.bytes[self.at..self.at + n];
        self.at += n;
        out
    }
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let out = self.bytes[self.at..self.at + N]
            .try_into()
            .expect("length checked against the header");
        self.at += N;
        out
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
    fn vec3(&mut self) -> Vec3 {
        let mut c = [0.0f32; 3];
        for x in &mut c {
            *x = f32::from_le_bytes(self.take());
        }
        Vec3::from(c)
    }
}

/// The 64-bit FNV-1a hash (Fowler, Noll & Vo).
struct Fnv1a(u64);

impl Fnv1a {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;

    fn new() -> Self {
        Self(Self::OFFSET)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(Self::PRIME);
        }
    }
    fn finish(&self) -> u64 {
        self.0
    }
    fn hash(bytes: &[u8]) -> u64 {
        let mut h = Self::new();
        h.write(bytes);
        h.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::two_quads;

    fn solution(mesh: &Mesh) -> Solution {
        let n = mesh.vertices.len();
        Solution {
            irradiance: (0..n)
                .map(|i| Vec3::new(i as f32, 0.5, 1e-3 * i as f32))
                .collect(),
            unshot: (0..n).map(|i| Vec3::splat(0.25 * i as f32)).collect(),
            emission_pending: vec![true, false],
            ambient: Vec3::new(0.1, 0.2, 0.3),
            stats: SolveStats {
                shots: 7,
                rays: 12345,
                unshot_fraction: 0.01,
                stop_reason: StopReason::ShotLimit,
                emitted_power: [1.0, 2.0, 3.0],
                absorbed_power: [0.5, 1.0, 1.5],
                unshot_power: [0.1, 0.2, 0.3],
                lost_power: [0.0, -1e-6, 1e-6],
                sky_power: [0.25, 0.5, 0.75],
                seconds: 0.5,
            },
        }
    }

    #[test]
    fn fnv1a_matches_the_published_test_vectors() {
        assert_eq!(Fnv1a::hash(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(Fnv1a::hash(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(Fnv1a::hash(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn round_trips_bit_for_bit() {
        let mesh = two_quads();
        let s = solution(&mesh);
        let (_, back) = decode(&encode(&mesh, &[&s]), mesh.clone(), Path::new("s.bin")).unwrap();
        let back = &back[0];
        assert_eq!(back.irradiance, s.irradiance);
        assert_eq!(back.unshot, s.unshot);
        assert_eq!(back.emission_pending, s.emission_pending);
        assert_eq!(back.ambient, s.ambient);
        assert_eq!(back.stats.shots, 7);
        assert_eq!(back.stats.stop_reason, StopReason::ShotLimit);
        assert_eq!(back.stats.lost_power, s.stats.lost_power);
        assert_eq!(back.stats.sky_power, s.stats.sky_power);
    }

    #[test]
    fn every_truncation_and_every_flipped_byte_is_an_error() {
        let mesh = two_quads();
        let bytes = encode(&mesh, &[&solution(&mesh)]);
        let path = Path::new("dir/s.bin");
        for len in 0..bytes.len() {
            let err = decode(&bytes[..len], mesh.clone(), path)
                .unwrap_err()
                .to_string();
            assert!(err.starts_with("dir/s.bin: "), "{err}");
            if len >= MAGIC.len() {
                assert!(err.contains("truncated"), "{len}: {err}");
            }
        }
        for at in 0..bytes.len() {
            let mut b = bytes.clone();
            b[at] ^= 0x10;
            assert!(
                decode(&b, mesh.clone(), path).is_err(),
                "flip at {at} passed"
            );
        }
    }

    #[test]
    fn foreign_newer_and_mismatched_files_say_so() {
        let mesh = two_quads();
        let bytes = encode(&mesh, &[&solution(&mesh)]);
        let p = Path::new("s.bin");
        let err = decode(b"\x89PNG\r\n\x1a\n and more", mesh.clone(), p).unwrap_err();
        assert!(err.to_string().contains("not a diffusor solution"), "{err}");

        let mut newer = bytes.clone();
        newer[8] = 5;
        let err = decode(&newer, mesh.clone(), p).unwrap_err();
        assert!(err.to_string().contains("version 5"), "{err}");

        // The same counts but a moved vertex: the position hash catches it.
        let mut moved = mesh.clone();
        moved.vertices[3].position.x += 1e-3;
        let err = decode(&bytes, moved, p).unwrap_err();
        assert!(err.to_string().contains("vertex positions"), "{err}");

        let mut recoloured = mesh.clone();
        recoloured.patches[1].reflectance.x = 0.25;
        let err = decode(&bytes, recoloured, p).unwrap_err();
        assert!(err.to_string().contains("materials"), "{err}");

        // Lights added, or moved: their hash joins the materials'.
        let mut lit = mesh.clone();
        lit.point_lights.push(crate::scene::PointLight {
            name: "lights[0]".into(),
            position: Vec3::new(0.5, 0.5, 2.0),
            intensity: Vec3::ONE,
            spot: None,
            luminaire: None,
        });
        let err = decode(&bytes, lit.clone(), p).unwrap_err();
        assert!(err.to_string().contains("lights"), "{err}");
        let lit_bytes = encode(&lit, &[&solution(&lit)]);
        assert!(decode(&lit_bytes, lit.clone(), p).is_ok());
        let mut moved_light = lit;
        moved_light.point_lights[0].position.z += 1e-3;
        assert!(decode(&lit_bytes, moved_light, p).is_err());

        // A sky added, or changed: its hash joins the materials' too.
        let mut sky = mesh.clone();
        sky.sky = Some(crate::scene::Sky::Uniform(Vec3::ONE));
        let err = decode(&bytes, sky.clone(), p).unwrap_err();
        assert!(err.to_string().contains("lights"), "{err}");
        let sky_bytes = encode(&sky, &[&solution(&sky)]);
        assert!(decode(&sky_bytes, sky.clone(), p).is_ok());
        let mut overcast = sky;
        overcast.sky = Some(crate::scene::Sky::CieOvercast(Vec3::ONE));
        assert!(decode(&sky_bytes, overcast, p).is_err());

        let mut fewer = mesh.clone();
        fewer.vertices.pop();
        let err = decode(&bytes, fewer, p).unwrap_err();
        assert!(err.to_string().contains("vertices"), "{err}");
    }

    #[test]
    fn a_refined_mesh_comes_back_refined() {
        let base = two_quads();
        let (mesh, _) = base.refined(&[5]);
        let (mesh, _) = mesh.refined(&[0, 1]);
        assert!(mesh.elements.len() > base.elements.len());
        let s = solution(&mesh);
        let bytes = encode(&mesh, &[&s]);
        let (back_mesh, back) = decode(&bytes, base.clone(), Path::new("s.bin")).unwrap();
        assert_eq!(back_mesh.elements.len(), mesh.elements.len());
        assert_eq!(Fingerprint::of(&back_mesh), Fingerprint::of(&mesh));
        assert_eq!(back[0].irradiance, s.irradiance);
        // The unrefined mesh's solution does not fit the refined file's flags
        // any more than the other way round.
        let plain = encode(&base, &[&solution(&base)]);
        assert!(decode(&plain, base.clone(), Path::new("s.bin")).is_ok());
        let err = decode(&bytes[..bytes.len() - 9], base, Path::new("s.bin")).unwrap_err();
        assert!(err.to_string().contains("truncated"), "{err}");
    }

    /// Two quads facing each other, each emitting in its own light group.
    fn two_groups() -> Mesh {
        Mesh::build(
            &crate::mesh::tests_support::scene(
                r#"(
            materials: { "m": (reflectance: (0.5, 0.5, 0.5), emission: (1, 1, 1)) },
            objects: [
                (name: "floor", shape: Quad([(0,0,0), (1,0,0), (1,1,0), (0,1,0)]), material: "m", group: "floor"),
                (name: "ceiling", shape: Quad([(0,0,1), (0,1,1), (1,1,1), (1,0,1)]), material: "m", group: "ceiling"),
            ],
        )"#,
            ),
            0.25,
        )
        .unwrap()
    }

    #[test]
    fn every_groups_solution_round_trips_and_the_groups_must_match() {
        let mesh = two_groups();
        assert_eq!(mesh.light_groups.names, ["ceiling", "floor"]);
        let (a, mut b) = (solution(&mesh), solution(&mesh));
        b.irradiance[0] = Vec3::splat(7.0);
        b.stats.shots = 9;
        let bytes = encode(&mesh, &[&a, &b]);
        let p = Path::new("s.bin");
        let (_, back) = decode(&bytes, mesh.clone(), p).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0].irradiance, a.irradiance);
        assert_eq!(back[1].irradiance, b.irradiance);
        assert_eq!(back[1].stats.shots, 9);
        // The same surfaces with the groups renamed, or merged into one.
        let mut renamed = mesh.clone();
        renamed.light_groups.names[1] = "ground".into();
        let err = decode(&bytes, renamed, p).unwrap_err().to_string();
        assert!(
            err.contains("light groups ceiling, floor; the scene now has ceiling, ground"),
            "{err}"
        );
        let mut merged = mesh.clone();
        merged.light_groups = Default::default();
        let err = decode(&bytes, merged, p).unwrap_err().to_string();
        assert!(err.contains("the scene now has default"), "{err}");
        // Every truncation of a file of several groups is still called one.
        for len in MAGIC.len()..bytes.len() {
            let err = decode(&bytes[..len], mesh.clone(), p)
                .unwrap_err()
                .to_string();
            assert!(err.contains("truncated"), "{len}: {err}");
        }
    }

    /// A version-3 file: version 4's bytes of one group without the group
    /// count and name, version 3, and its own checksum.
    fn as_version_3(v4: &[u8], mesh: &Mesh) -> Vec<u8> {
        let flags = split_flags(mesh).len();
        let names = 4 + mesh
            .light_groups
            .names
            .iter()
            .map(|n| 4 + n.len())
            .sum::<usize>();
        let at = HEADER + flags;
        let mut v3 = [&v4[..at], &v4[at + names..v4.len() - CHECKSUM]].concat();
        v3[8..12].copy_from_slice(&VERSION_BEFORE_GROUPS.to_le_bytes());
        let sum = Fnv1a::hash(&v3);
        v3.extend_from_slice(&sum.to_le_bytes());
        v3
    }

    #[test]
    fn a_version_3_file_is_read_for_one_group_and_refused_for_several() {
        let mesh = two_quads();
        let s = solution(&mesh);
        let v3 = as_version_3(&encode(&mesh, &[&s]), &mesh);
        let (_, back) = decode(&v3, mesh.clone(), Path::new("s.bin")).unwrap();
        assert_eq!(back.len(), 1);
        assert_eq!(back[0].irradiance, s.irradiance);
        assert_eq!(back[0].unshot, s.unshot);
        // Lights in two groups: a version-3 file was solved with all on.
        let grouped = two_groups();
        let mut merged = grouped.clone();
        merged.light_groups = Default::default();
        let v3 = as_version_3(&encode(&merged, &[&s]), &merged);
        let err = decode(&v3, grouped, Path::new("s.bin"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("before light groups (format version 3)")
                && err.contains("solve it again"),
            "{err}"
        );
    }
}
