//! Enclosures: closed shells of pieces that no light crosses.
//!
//! A set of pieces in which every edge is shared by exactly two of them is a
//! closed surface, and a closed surface separates space (Jordan–Brouwer): no
//! straight segment joins its inside to its outside without meeting it. So a
//! shot from inside a sealed room cannot reach a receiver outside it, and the
//! source-to-vertex estimator skips such receivers without a Lambert factor or
//! a shadow ray ([`Enclosures::reaches`]): a shot costs the receivers it can
//! reach, not the whole building.
//!
//! Enclosures are the inward shells: rooms, whose faces look in. An outward
//! shell (a solid's surface) would hide only the inside of the solid.
//!
//! Every test leans towards "can reach": a shell that is not edge-manifold,
//! not consistently wound or not enclosing volume behind its faces is not an
//! enclosure; a piece that
//! pierces a shell, or whose inside/outside test is ambiguous, lies on both
//! sides of it. A wrong "both" costs rays that all end occluded; only a wrong
//! "inside" or "outside" could remove light, and the tests are written so that
//! it cannot for a closed shell (see [`Enclosures::find`]).
//!
//! Invariant: culling changes no delivered value. A receiver culled by an
//! enclosure would have found every shadow ray occluded, so the solution is the
//! same bit for bit with and without enclosures (tested in
//! `tests/pipeline/enclosure_culling.rs`).

use super::{Mesh, Piece, Side};
use glam::{DVec3, Vec3};
use std::collections::HashMap;

/// The piece lies (or faces) inside the enclosure.
const INSIDE: u8 = 1;
/// The piece lies (or faces) outside it: the default for a piece with no entry.
const OUTSIDE: u8 = 2;
/// Both: it pierces the shell, or the test could not tell.
const BOTH: u8 = INSIDE | OUTSIDE;

/// Work allowed for classifying pieces against shells (piece–triangle tests);
/// a shell that would exceed what is left is not used (it only costs culling).
const CLASSIFY_BUDGET: u64 = 200_000_000;

/// The scene's enclosures and, per piece, the side of each that it lies on.
#[derive(Clone, Debug, Default)]
pub struct Enclosures {
    /// Number of enclosures.
    count: u32,
    /// Piece p's entries are `entries[offsets[p]..offsets[p + 1]]`.
    offsets: Vec<u32>,
    /// (enclosure, side mask) for every enclosure a piece is not simply
    /// outside of; sorted by enclosure within a piece.
    entries: Vec<(u32, u8)>,
    /// Per enclosure, what sides a point: its box and, for a shell of at most
    /// [`POINT_TEST_FACETS`] triangles, its facets (`None`: a point in its
    /// box is on both sides).
    shapes: Vec<Shape>,
    /// Length tolerance of the point tests, metres.
    tolerance: f64,
}

/// The largest shell whose facets are kept for siding points (point lights):
/// a room's few dozen triangles, not a million-triangle model's.
const POINT_TEST_FACETS: usize = 4096;

/// An enclosure's box and facets.
#[derive(Clone, Debug)]
struct Shape {
    lo: DVec3,
    hi: DVec3,
    facets: Option<Vec<Facet>>,
}

/// The sides of every enclosure that one shooter lights.
#[derive(Clone, Debug)]
pub struct ShooterRegions {
    /// Per enclosure: the side mask its pieces shoot into.
    masks: Vec<u8>,
    /// The enclosures the shooter lies strictly inside.
    inside: Vec<u32>,
}

impl Enclosures {
    /// None: every piece can reach every other.
    pub fn none() -> Self {
        Self::default()
    }

    /// Number of enclosures found.
    pub fn count(&self) -> usize {
        self.count as usize
    }

    fn entries_of(&self, piece: usize) -> &[(u32, u8)] {
        if self.offsets.is_empty() {
            return &[];
        }
        &self.entries[self.offsets[piece] as usize..self.offsets[piece + 1] as usize]
    }

    /// Finds the closed shells among `mesh`'s pieces and sides every piece.
    ///
    /// A shell is a connected set of pieces (one-sided faces and the fronts of
    /// two-sided ones; a back shares its front's geometry) joined along welded
    /// edges, in which every edge is shared by exactly two pieces wound in
    /// opposite directions, with a negative signed volume: then its normals all
    /// point inwards (a room seen from inside) and each member faces inside.
    /// (An outward shell, a solid's surface, is not kept.)
    /// A piece off the shell is on both sides if one of its edges crosses a
    /// shell triangle's interior, or a shell edge crosses its interior, or its
    /// sample points (its centre, and its corners drawn 1 % towards it) are not
    /// all found on one side by a parity count along rays; else on that side.
    pub fn find(mesh: &Mesh) -> Self {
        let n = mesh.pieces.len();
        let diagonal = f64::from(mesh.scene_diagonal).max(f64::MIN_POSITIVE);
        let quantum = 1e-6 * diagonal;
        // A back's geometry is its front's.
        let front_of: Vec<usize> = (0..n).map(|p| front_twin(mesh, p)).collect();
        let geometric: Vec<usize> = (0..n).filter(|&p| front_of[p] == p).collect();

        // Weld corners, then count each undirected edge and note its direction.
        let mut ids: HashMap<[i64; 3], u32> = HashMap::new();
        let mut corner_ids = vec![[0u32; 4]; n];
        for &p in &geometric {
            for (k, c) in mesh.pieces[p].corners.iter().enumerate() {
                let key = (c.as_dvec3() / quantum).round().as_i64vec3().to_array();
                let next = ids.len() as u32;
                corner_ids[p][k] = *ids.entry(key).or_insert(next);
            }
        }
        // Per undirected edge: how many pieces run along it, and the first two
        // with whether each runs it a → b (no list per edge: a million-piece
        // model has millions of edges).
        let piece_edges = |p: usize| {
            let c = corner_ids[p];
            (0..4).filter_map(move |k| {
                let (a, b) = (c[k], c[(k + 1) % 4]);
                (a != b).then_some(((a.min(b), a.max(b)), a < b))
            })
        };
        let mut edges: HashMap<(u32, u32), EdgeUse> = HashMap::new();
        for &p in &geometric {
            for (key, forward) in piece_edges(p) {
                let side = (p as u32, forward);
                edges
                    .entry(key)
                    .and_modify(|e| {
                        if e.count == 1 {
                            e.second = side;
                        }
                        e.count += 1;
                    })
                    .or_insert(EdgeUse {
                        first: side,
                        second: side,
                        count: 1,
                    });
            }
        }
        let mut parent: Vec<u32> = (0..n as u32).collect();
        let mut open = vec![false; n];
        let mut bad = std::collections::HashSet::new();
        for (key, e) in &edges {
            let ((p, forward_p), (q, forward_q)) = (e.first, e.second);
            if e.count == 2 && forward_p != forward_q && p != q {
                union(&mut parent, p, q);
            } else {
                bad.insert(*key);
            }
        }
        // Every piece on an edge that is not shared by exactly two oppositely
        // wound pieces is on no shell.
        if !bad.is_empty() {
            for &p in &geometric {
                if piece_edges(p).any(|(key, _)| bad.contains(&key)) {
                    open[p] = true;
                }
            }
        }
        // Components as runs of (root, piece) sorted by root: no map of a
        // list per component (most pieces of a large model are components of
        // one, open). A root is its component's smallest piece, so the shells
        // come out ordered by their first piece, whatever the hashing did.
        let mut by_root: Vec<(u32, u32)> = geometric
            .iter()
            .map(|&p| (find_root(&mut parent, p as u32), p as u32))
            .collect();
        by_root.sort_unstable();
        let shells: Vec<Vec<usize>> = by_root
            .chunk_by(|a, b| a.0 == b.0)
            .filter(|run| run.len() >= 4 && run.iter().all(|&(_, p)| !open[p as usize]))
            .map(|run| run.iter().map(|&(_, p)| p as usize).collect())
            .collect();

        let boxes: Vec<(DVec3, DVec3)> = mesh.pieces.iter().map(piece_box).collect();
        let grid = BoxGrid::new(&geometric, &boxes);
        let mut stamp = vec![u32::MAX; n];
        // The current shell's members (cleared after each shell).
        let mut on_shell = vec![false; n];
        // (enclosure, side, whether the piece is on that shell).
        let mut per_piece: Vec<Vec<(u32, u8, bool)>> = vec![Vec::new(); n];
        let mut budget = CLASSIFY_BUDGET;
        let mut count = 0u32;
        let mut shapes = Vec::new();
        for (query, shell) in shells.iter().enumerate() {
            let triangles: Vec<[DVec3; 3]> = shell
                .iter()
                .flat_map(|&p| piece_triangles(&mesh.pieces[p]))
                .collect();
            let volume: f64 = triangles
                .iter()
                .map(|[a, b, c]| a.dot(b.cross(*c)) / 6.0)
                .sum();
            let (lo, hi) = shell
                .iter()
                .map(|&p| boxes[p])
                .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, h), (a, b)| {
                    (l.min(a), h.max(b))
                });
            let extent = hi - lo;
            // Only inward shells (rooms: normals in, volume < 0) are kept. An
            // outward shell is a solid's surface: it hides only what lies
            // inside the solid, where a scene puts nothing, and siding every
            // piece near it costs (`benches/enclosure.rs`: 67 000 closed
            // boxes, 2.2 s) for no ray saved.
            // (false for a NaN volume too)
            let encloses = volume < -1e-9 * extent.x * extent.y * extent.z;
            if !encloses {
                continue;
            }
            let pad = DVec3::splat(1e-6 * diagonal);
            shell.iter().for_each(|&p| on_shell[p] = true);
            let candidates: Vec<usize> = grid
                .near(lo - pad, hi + pad, &mut stamp, query as u32)
                .into_iter()
                .filter(|&p| !on_shell[p])
                .filter(|&p| boxes[p].0.cmple(hi + pad).all() && boxes[p].1.cmpge(lo - pad).all())
                .collect();
            shell.iter().for_each(|&p| on_shell[p] = false);
            let cost = (candidates.len() as u64 + 1) * triangles.len() as u64 * 12;
            if cost > budget {
                continue;
            }
            budget -= cost;
            let k = count;
            count += 1;
            let facing = INSIDE;
            for &p in shell {
                per_piece[p].push((k, facing, true));
            }
            let tolerance = 1e-7 * diagonal;
            let shell_facets = facets(triangles.iter().copied());
            for p in candidates {
                let side = side_of(&mesh.pieces[p], &shell_facets, tolerance);
                if side != OUTSIDE {
                    per_piece[p].push((k, side, false));
                }
            }
            shapes.push(Shape {
                lo: lo - pad,
                hi: hi + pad,
                facets: (shell_facets.len() <= POINT_TEST_FACETS).then_some(shell_facets),
            });
        }
        // Backs: off a shell, their front's side; on it, the other side.
        for p in 0..n {
            let f = front_of[p];
            if f != p {
                per_piece[p] = per_piece[f]
                    .iter()
                    .map(|&(k, m, member)| (k, if member { BOTH ^ m } else { m }, member))
                    .collect();
            }
        }
        let mut offsets = Vec::with_capacity(n + 1);
        let mut entries = Vec::new();
        offsets.push(0);
        for list in per_piece {
            entries.extend(list.into_iter().map(|(k, m, _)| (k, m)));
            offsets.push(entries.len() as u32);
        }
        Enclosures {
            count,
            offsets,
            entries,
            shapes,
            tolerance: 1e-7 * diagonal,
        }
    }

    /// The sides of each enclosure that a point light at `p` shines into:
    /// outside every enclosure whose box does not hold it; for one whose box
    /// does, the side a parity count finds, or both when it cannot tell (a
    /// light on a wall, a shell too large to keep its facets).
    pub fn point(&self, p: Vec3) -> ShooterRegions {
        let p = p.as_dvec3();
        let mut masks = vec![OUTSIDE; self.count as usize];
        let mut inside_only = Vec::new();
        for (k, shape) in self.shapes.iter().enumerate() {
            if !(p.cmpge(shape.lo).all() && p.cmple(shape.hi).all()) {
                continue;
            }
            masks[k] = match shape
                .facets
                .as_deref()
                .and_then(|f| inside(p, f, self.tolerance))
            {
                Some(true) => INSIDE,
                Some(false) => OUTSIDE,
                None => BOTH,
            };
            if masks[k] == INSIDE {
                inside_only.push(k as u32);
            }
        }
        ShooterRegions {
            masks,
            inside: inside_only,
        }
    }

    /// The sides of each enclosure that patch `patch` shoots into: the union
    /// over its pieces (a piece with no entry for an enclosure is outside it).
    pub fn shooter(&self, mesh: &Mesh, patch: u32) -> ShooterRegions {
        let mut masks = vec![OUTSIDE; self.count as usize];
        if self.count == 0 {
            return ShooterRegions {
                masks,
                inside: Vec::new(),
            };
        }
        let range = mesh.patches[patch as usize].pieces.clone();
        let pieces = range.len();
        let mut seen: HashMap<u32, (u8, usize)> = HashMap::new();
        for p in range {
            for &(k, m) in self.entries_of(p as usize) {
                let e = seen.entry(k).or_insert((0, 0));
                e.0 |= m;
                e.1 += 1;
            }
        }
        let mut inside = Vec::new();
        for (k, (m, with_entry)) in seen {
            let m = if with_entry < pieces { m | OUTSIDE } else { m };
            masks[k as usize] = m;
            if m == INSIDE {
                inside.push(k);
            }
        }
        inside.sort_unstable();
        ShooterRegions { masks, inside }
    }

    /// Whether light from a shooter with `regions` can reach piece `piece`:
    /// false only when some enclosure has the two on opposite sides.
    pub fn reaches(&self, regions: &ShooterRegions, piece: usize) -> bool {
        if self.count == 0 {
            return true;
        }
        let entries = self.entries_of(piece);
        entries
            .iter()
            .all(|&(k, m)| regions.masks[k as usize] & m != 0)
            && regions.inside.iter().all(|k| {
                entries
                    .binary_search_by_key(k, |&(kk, _)| kk)
                    .is_ok_and(|i| entries[i].1 & INSIDE != 0)
            })
    }
}

/// The pieces along one welded edge: the first two, each with whether it runs
/// the edge from its lower corner id to its higher, and how many in all.
#[derive(Clone, Copy)]
struct EdgeUse {
    first: (u32, bool),
    second: (u32, bool),
    count: u32,
}

/// Pieces binned by bounding box on a uniform grid over the scene, so that
/// the pieces near a shell are found without testing every piece against
/// every shell (a model of many closed objects: 67 000 boxes in
/// `benches/support::big_room`). A piece whose box covers more than
/// [`BoxGrid::MAX_CELLS`] cells is kept aside and offered to every query.
struct BoxGrid {
    lo: DVec3,
    cell: DVec3,
    n: [usize; 3],
    cells: Vec<Vec<u32>>,
    large: Vec<u32>,
}

impl BoxGrid {
    const MAX_CELLS: usize = 64;

    fn new(pieces: &[usize], boxes: &[(DVec3, DVec3)]) -> Self {
        let (lo, hi) = pieces
            .iter()
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, h), &p| {
                (l.min(boxes[p].0), h.max(boxes[p].1))
            });
        let side = ((pieces.len() as f64).cbrt().ceil() as usize).clamp(1, 64);
        let extent = (hi - lo).max(DVec3::splat(f64::MIN_POSITIVE));
        let mut grid = BoxGrid {
            lo,
            cell: extent / side as f64,
            n: [side; 3],
            cells: vec![Vec::new(); side * side * side],
            large: Vec::new(),
        };
        if pieces.is_empty() {
            return grid;
        }
        for &p in pieces {
            let (a, b) = grid.range(boxes[p].0, boxes[p].1);
            let covered = (0..3).map(|k| b[k] - a[k] + 1).product::<usize>();
            if covered > Self::MAX_CELLS {
                grid.large.push(p as u32);
                continue;
            }
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    for x in a[0]..=b[0] {
                        let i = grid.index(x, y, z);
                        grid.cells[i].push(p as u32);
                    }
                }
            }
        }
        grid
    }

    fn index(&self, x: usize, y: usize, z: usize) -> usize {
        (z * self.n[1] + y) * self.n[0] + x
    }

    /// The cell index range (inclusive) a box covers, clamped to the grid.
    fn range(&self, lo: DVec3, hi: DVec3) -> ([usize; 3], [usize; 3]) {
        let at = |v: DVec3, k: usize| {
            let c = ((v[k] - self.lo[k]) / self.cell[k]).floor();
            (c.max(0.0) as usize).min(self.n[k] - 1)
        };
        (
            [at(lo, 0), at(lo, 1), at(lo, 2)],
            [at(hi, 0), at(hi, 1), at(hi, 2)],
        )
    }

    /// Every piece binned in a cell that box (`lo`, `hi`) covers, and the
    /// large ones, each once (`stamp`, one slot per piece, marks query `query`).
    fn near(&self, lo: DVec3, hi: DVec3, stamp: &mut [u32], query: u32) -> Vec<usize> {
        let mut out = Vec::new();
        let (a, b) = self.range(lo, hi);
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                for x in a[0]..=b[0] {
                    for &p in &self.cells[self.index(x, y, z)] {
                        if stamp[p as usize] != query {
                            stamp[p as usize] = query;
                            out.push(p as usize);
                        }
                    }
                }
            }
        }
        out.extend(self.large.iter().map(|&p| p as usize));
        // Bins are visited in a fixed order, but a piece's first bin varies:
        // sorted, the classification's order (and so its budget) is fixed.
        out.sort_unstable();
        out
    }
}

/// The front piece whose geometry piece `p` shares: itself unless `p` is on
/// the back of a two-sided face (the patch right after its front, pieces in
/// the same order).
fn front_twin(mesh: &Mesh, p: usize) -> usize {
    let patch = mesh.pieces[p].patch as usize;
    if mesh.patches[patch].side != Side::Back || patch == 0 {
        return p;
    }
    let front = &mesh.patches[patch - 1];
    let back = &mesh.patches[patch];
    p - (back.pieces.start - front.pieces.start) as usize
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find_root(parent, a), find_root(parent, b));
    if ra != rb {
        // The smaller root wins: the forest, and so the shells, do not depend
        // on the order edges are visited in.
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi as usize] = lo;
    }
}

fn find_root(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        let up = parent[parent[a as usize] as usize];
        parent[a as usize] = up;
        a = up;
    }
    a
}

fn piece_box(piece: &Piece) -> (DVec3, DVec3) {
    piece
        .corners
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, h), c| {
            (l.min(c.as_dvec3()), h.max(c.as_dvec3()))
        })
}

/// A piece as one or two triangles (f64), wound like its corners.
fn piece_triangles(piece: &Piece) -> Vec<[DVec3; 3]> {
    let [a, b, c, d] = piece.corners.map(Vec3::as_dvec3);
    if piece.triangle {
        vec![[a, b, c]]
    } else {
        vec![[a, b, c], [a, c, d]]
    }
}

/// The side mask of piece `piece` (not on the shell) against the shell's
/// `triangles`; `tolerance` (m) is how far from a plane or an edge a crossing
/// must be to count as one.
fn side_of(piece: &Piece, shell: &[Facet], tolerance: f64) -> u8 {
    let own = facets(piece_triangles(piece));
    let corners = piece.corners.map(Vec3::as_dvec3);
    let outline: Vec<(DVec3, DVec3)> = (0..4)
        .map(|k| (corners[k], corners[(k + 1) % 4]))
        .filter(|(a, b)| a.distance(*b) > tolerance)
        .collect();
    let pierced = shell.iter().any(|t| {
        outline.iter().any(|&(a, b)| crosses(a, b, t, tolerance))
            || (0..3).any(|k| {
                own.iter()
                    .any(|o| crosses(t.corners[k], t.corners[(k + 1) % 3], o, tolerance))
            })
    });
    if pierced {
        return BOTH;
    }
    let centre = corners.iter().sum::<DVec3>() / 4.0;
    let mut side = 0u8;
    for point in std::iter::once(centre).chain(corners.iter().map(|c| *c + (centre - *c) * 0.01)) {
        match inside(point, shell, tolerance) {
            Some(true) => side |= INSIDE,
            Some(false) => side |= OUTSIDE,
            None => return BOTH,
        }
    }
    side
}

/// A shell or piece triangle with what the crossing tests need made once:
/// its unit normal and the unit inward normals of its edges.
#[derive(Clone, Debug)]
struct Facet {
    corners: [DVec3; 3],
    normal: DVec3,
    inward: [DVec3; 3],
}

impl Facet {
    /// `None` for a degenerate triangle (it can be crossed by nothing).
    fn new(t: [DVec3; 3]) -> Option<Self> {
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        let len = n.length();
        if len <= 0.0 || !len.is_finite() {
            return None;
        }
        let normal = n / len;
        let inward = [0, 1, 2].map(|k| normal.cross(t[(k + 1) % 3] - t[k]).normalize_or_zero());
        Some(Facet {
            corners: t,
            normal,
            inward,
        })
    }

    /// The smallest signed distance of plane point `x` from the edges,
    /// positive inside.
    fn edge_margin(&self, x: DVec3) -> f64 {
        (0..3)
            .map(|k| self.inward[k].dot(x - self.corners[k]))
            .fold(f64::INFINITY, f64::min)
    }
}

fn facets(triangles: impl IntoIterator<Item = [DVec3; 3]>) -> Vec<Facet> {
    triangles.into_iter().filter_map(Facet::new).collect()
}

/// Whether segment a–b crosses facet `t` properly: its ends on strictly
/// opposite sides of the plane (beyond `tolerance`) and the crossing point
/// strictly inside the triangle (beyond `tolerance` from each edge).
fn crosses(a: DVec3, b: DVec3, t: &Facet, tolerance: f64) -> bool {
    let (da, db) = (
        t.normal.dot(a - t.corners[0]),
        t.normal.dot(b - t.corners[0]),
    );
    if !((da > tolerance && db < -tolerance) || (da < -tolerance && db > tolerance)) {
        return false;
    }
    let x = a + (b - a) * (da / (da - db));
    t.edge_margin(x) > tolerance
}

/// Directions for the parity count: fixed, unit, and along no axis or
/// diagonal, so that rays rarely graze the edges of axis-aligned geometry.
const PARITY_DIRECTIONS: [DVec3; 5] = [
    DVec3::new(
        0.267_261_241_912_424_4,
        0.534_522_483_824_848_8,
        0.801_783_725_737_273_2,
    ),
    DVec3::new(
        -0.620_173_672_946_042_4,
        0.248_069_469_178_416_9,
        0.744_208_407_535_250_8,
    ),
    DVec3::new(
        0.455_842_305_838_552_1,
        -0.683_763_458_757_828_2,
        0.569_802_882_298_190_2,
    ),
    DVec3::new(
        -0.311_085_508_419_128_6,
        -0.829_561_355_784_342_8,
        -0.466_628_262_628_692_9,
    ),
    DVec3::new(0.707_106_781_186_547_5, 0.1, -0.699_999_999_999_999_9),
];

/// Whether `point` is inside the closed shell `triangles`, by the parity of
/// the crossings along a ray; a ray that passes within `tolerance` of an edge
/// or starts on the shell is not trusted, and two trusted rays must agree.
/// `None` when they cannot be had.
fn inside(point: DVec3, facets: &[Facet], tolerance: f64) -> Option<bool> {
    let mut verdicts = PARITY_DIRECTIONS
        .iter()
        .filter_map(|d| crossings(point, d.normalize(), facets, tolerance).map(|c| c % 2 == 1));
    let first = verdicts.next()?;
    let second = verdicts.next()?;
    (first == second).then_some(first)
}

/// The number of shell facets the ray from `o` along unit `d` crosses, or
/// `None` if it grazes an edge or starts on a facet.
fn crossings(o: DVec3, d: DVec3, facets: &[Facet], tolerance: f64) -> Option<u32> {
    let mut count = 0;
    for t in facets {
        let denom = t.normal.dot(d);
        let dist = t.normal.dot(o - t.corners[0]);
        if denom.abs() <= 1e-12 {
            // Parallel: only a ray in the triangle's plane could graze it.
            if dist.abs() <= tolerance {
                return None;
            }
            continue;
        }
        let s = -dist / denom;
        let margin = t.edge_margin(o + d * s);
        if margin < -tolerance {
            continue;
        }
        if margin <= tolerance || s.abs() <= tolerance {
            if s >= -tolerance {
                return None;
            }
            continue;
        }
        if s > 0.0 {
            count += 1;
        }
    }
    Some(count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tests_support::scene;

    /// Two rooms 4 × 3 × 3 m, 0.2 m apart, each an inward box with a lamp
    /// under its ceiling and an outward block on its floor; `extra` adds objects.
    fn rooms(extra: &str) -> Mesh {
        let text = format!(
            r#"(
            materials: {{
                "wall": (reflectance: (0.5, 0.5, 0.5)),
                "lamp": (reflectance: (0, 0, 0), emission: (10, 10, 10)),
                "two": (reflectance: (0.5, 0.5, 0.5), two_sided: true),
            }},
            objects: [
                (name: "room a", shape: Box(min: (0, 0, 0), max: (4, 3, 3), inward: true), material: "wall"),
                (name: "room b", shape: Box(min: (4.2, 0, 0), max: (8.2, 3, 3), inward: true), material: "wall"),
                (name: "lamp a", shape: Quad([(1.5, 2.9, 1), (2.5, 2.9, 1), (2.5, 2.9, 2), (1.5, 2.9, 2)]), material: "lamp"),
                (name: "block a", shape: Box(min: (1, 0, 1), max: (2, 1, 2)), material: "wall"),
                {extra}
            ],
        )"#
        );
        Mesh::build(&scene(&text), 0.5).unwrap()
    }

    fn patches_of(mesh: &Mesh, object: u32) -> Vec<u32> {
        (0..mesh.patches.len() as u32)
            .filter(|&p| mesh.patches[p as usize].object == object)
            .collect()
    }

    /// Whether every piece of `to` can be reached by the first patch of `from`.
    fn reaches_object(mesh: &Mesh, from: u32, to: u32) -> Vec<bool> {
        let shooter = patches_of(mesh, from)[0];
        let regions = mesh.enclosures.shooter(mesh, shooter);
        patches_of(mesh, to)
            .iter()
            .flat_map(|&p| mesh.patches[p as usize].pieces.clone())
            .map(|piece| mesh.enclosures.reaches(&regions, piece as usize))
            .collect()
    }

    #[test]
    fn sealed_rooms_are_enclosures_and_a_solid_block_is_not() {
        let mesh = rooms("");
        assert_eq!(
            mesh.enclosures.count(),
            2,
            "two rooms; the block is a solid, not a room"
        );
        // The lamp lights its own room and the block in it, not the other room.
        assert!(reaches_object(&mesh, 2, 0).iter().all(|&r| r));
        assert!(reaches_object(&mesh, 2, 3).iter().all(|&r| r));
        let other = reaches_object(&mesh, 2, 1);
        assert_eq!(other.len(), 6);
        assert!(other.iter().all(|&r| !r));
        // Room b's walls reach each other but not room a, its lamp or its block.
        assert!(reaches_object(&mesh, 1, 1).iter().all(|&r| r));
        for to in [0, 2, 3] {
            assert!(reaches_object(&mesh, 1, to).iter().all(|&r| !r), "{to}");
        }
        // The block's faces face out of the block, into room a.
        assert!(reaches_object(&mesh, 3, 0).iter().all(|&r| r));
        assert!(reaches_object(&mesh, 3, 2).iter().all(|&r| r));
    }

    #[test]
    fn a_point_is_sided_by_its_rooms_and_on_a_wall_by_none() {
        let mesh = rooms("");
        let reached = |p: Vec3, object: u32| -> Vec<bool> {
            let regions = mesh.enclosures.point(p);
            patches_of(&mesh, object)
                .iter()
                .flat_map(|&q| mesh.patches[q as usize].pieces.clone())
                .map(|piece| mesh.enclosures.reaches(&regions, piece as usize))
                .collect()
        };
        // In room a: its walls and block, not room b.
        let in_a = Vec3::new(2.0, 1.5, 1.5);
        assert!(reached(in_a, 0).iter().all(|&r| r));
        assert!(reached(in_a, 3).iter().all(|&r| r));
        assert!(reached(in_a, 1).iter().all(|&r| !r));
        // Between the rooms (in the wall's gap): neither room's inside.
        let between = Vec3::new(4.1, 1.5, 1.5);
        assert!(reached(between, 0).iter().all(|&r| !r));
        assert!(reached(between, 1).iter().all(|&r| !r));
        // On room a's wall: the parity test cannot tell, so both sides.
        let on_wall = Vec3::new(4.0, 1.5, 1.5);
        assert!(reached(on_wall, 0).iter().all(|&r| r));
        assert!(
            reached(on_wall, 1).iter().all(|&r| !r),
            "room b is still sealed"
        );
    }

    #[test]
    fn an_open_or_miswound_box_is_no_enclosure() {
        // Room b without its −z wall: five faces, so open.
        let open = |walls: &str| {
            format!(
                r#"(
                materials: {{ "m": (reflectance: (0.5, 0.5, 0.5)) }},
                objects: [
                    (name: "a", shape: Box(min: (0, 0, 0), max: (1, 1, 1), inward: true), material: "m"),
                    {walls}
                ],
            )"#
            )
        };
        let five =
            "(name: \"floor\", shape: Quad([(3,0,0), (3,0,1), (4,0,1), (4,0,0)]), material: \"m\"),
            (name: \"top\", shape: Quad([(3,1,0), (4,1,0), (4,1,1), (3,1,1)]), material: \"m\"),
            (name: \"left\", shape: Quad([(3,0,0), (3,1,0), (3,1,1), (3,0,1)]), material: \"m\"),
            (name: \"right\", shape: Quad([(4,0,0), (4,0,1), (4,1,1), (4,1,0)]), material: \"m\"),
            (name: \"back\", shape: Quad([(3,0,1), (3,1,1), (4,1,1), (4,0,1)]), material: \"m\"),";
        let mesh = Mesh::build(&scene(&open(five)), 0.5).unwrap();
        assert_eq!(mesh.enclosures.count(), 1, "only room a is closed");
        // The sixth face, wound like the others (inward): closed.
        let six = format!(
            "{five}\n(name: \"front\", shape: Quad([(3,0,0), (4,0,0), (4,1,0), (3,1,0)]), material: \"m\"),"
        );
        let mesh = Mesh::build(&scene(&open(&six)), 0.5).unwrap();
        assert_eq!(mesh.enclosures.count(), 2);
        // The sixth face wound the other way: not consistently oriented.
        let flipped = format!(
            "{five}\n(name: \"front\", shape: Quad([(3,0,0), (3,1,0), (4,1,0), (4,0,0)]), material: \"m\"),"
        );
        let mesh = Mesh::build(&scene(&open(&flipped)), 0.5).unwrap();
        assert_eq!(mesh.enclosures.count(), 1);
    }

    #[test]
    fn a_beam_through_the_wall_between_rooms_is_on_both_sides() {
        // A quad from room a into room b, through both rooms' walls.
        let mesh = rooms(
            r#"(name: "beam", shape: Quad([(3, 1.5, 1), (5, 1.5, 1), (5, 1.5, 2), (3, 1.5, 2)]), material: "wall"),"#,
        );
        assert_eq!(mesh.enclosures.count(), 2);
        assert!(
            reaches_object(&mesh, 2, 4).iter().all(|&r| r),
            "lamp a to the beam"
        );
        assert!(
            reaches_object(&mesh, 1, 4).iter().all(|&r| r),
            "room b to the beam"
        );
        // The beam shoots into both rooms.
        assert!(reaches_object(&mesh, 4, 0).iter().all(|&r| r));
        assert!(reaches_object(&mesh, 4, 1).iter().all(|&r| r));
    }

    #[test]
    fn two_sided_faces_and_backs_follow_their_front() {
        // A two-sided partition in room a, and a two-sided room (its fronts
        // face in, its backs out) with a lamp of its own.
        let mesh = rooms(
            r#"(name: "partition", shape: Quad([(3, 0, 0.5), (3, 0, 2.5), (3, 2, 2.5), (3, 2, 0.5)]), material: "two"),
            (name: "hall", shape: Box(min: (8.4, 0, 0), max: (12.4, 3, 3), inward: true), material: "two"),
            (name: "hall lamp", shape: Quad([(10, 2.9, 1), (11, 2.9, 1), (11, 2.9, 2), (10, 2.9, 2)]), material: "lamp"),"#,
        );
        assert_eq!(mesh.enclosures.count(), 3, "rooms a, b and the hall");
        let partition = patches_of(&mesh, 4);
        assert_eq!(partition.len(), 2, "front and back");
        let lamp_piece = mesh.patches[patches_of(&mesh, 2)[0] as usize].pieces.start;
        for &p in &partition {
            let regions = mesh.enclosures.shooter(&mesh, p);
            assert!(mesh.enclosures.reaches(&regions, lamp_piece as usize));
        }
        let hall = patches_of(&mesh, 5);
        assert_eq!(hall.len(), 12, "six fronts and six backs");
        let reached_from = |shooter: u32| -> Vec<(Side, bool)> {
            let regions = mesh.enclosures.shooter(&mesh, shooter);
            hall.iter()
                .map(|&p| {
                    let patch = &mesh.patches[p as usize];
                    let piece = patch.pieces.start as usize;
                    (patch.side, mesh.enclosures.reaches(&regions, piece))
                })
                .collect()
        };
        // The hall's lamp lights its fronts, not its backs (outside it).
        let lit = reached_from(patches_of(&mesh, 6)[0]);
        assert!(
            lit.iter().all(|&(side, r)| r == (side == Side::Front)),
            "{lit:?}"
        );
        // A back shoots outside: onto the other backs, not into the hall, and
        // not into room a either.
        let back = hall[1];
        assert_eq!(mesh.patches[back as usize].side, Side::Back);
        let lit = reached_from(back);
        assert!(
            lit.iter().all(|&(side, r)| r == (side == Side::Back)),
            "{lit:?}"
        );
        let regions = mesh.enclosures.shooter(&mesh, back);
        assert!(!mesh.enclosures.reaches(&regions, lamp_piece as usize));
    }

    #[test]
    fn parity_is_exact_off_the_shell_and_refuses_to_guess_on_it() {
        let unit = |lo: f64, hi: f64| {
            let c = |x, y, z| DVec3::new(x, y, z);
            let (a, b) = (lo, hi);
            // Outward-wound cube faces as triangles.
            let quads = [
                [c(a, a, a), c(a, b, a), c(b, b, a), c(b, a, a)],
                [c(a, a, b), c(b, a, b), c(b, b, b), c(a, b, b)],
                [c(a, a, a), c(b, a, a), c(b, a, b), c(a, a, b)],
                [c(a, b, a), c(a, b, b), c(b, b, b), c(b, b, a)],
                [c(a, a, a), c(a, a, b), c(a, b, b), c(a, b, a)],
                [c(b, a, a), c(b, b, a), c(b, b, b), c(b, a, b)],
            ];
            quads
                .iter()
                .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
                .collect::<Vec<_>>()
        };
        let cube = facets(unit(0.0, 1.0));
        let t = 1e-9;
        assert_eq!(inside(DVec3::splat(0.5), &cube, t), Some(true));
        assert_eq!(inside(DVec3::new(0.999, 0.001, 0.5), &cube, t), Some(true));
        assert_eq!(inside(DVec3::new(1.001, 0.5, 0.5), &cube, t), Some(false));
        assert_eq!(inside(DVec3::new(-3.0, 7.0, 2.0), &cube, t), Some(false));
        // A point on a face is neither.
        assert_eq!(inside(DVec3::new(1.0, 0.5, 0.5), &cube, t), None);
        // Nested cubes: inside the outer's shell, outside the inner's.
        let inner = facets(unit(0.25, 0.75));
        assert_eq!(inside(DVec3::new(0.1, 0.1, 0.1), &inner, t), Some(false));
        assert_eq!(inside(DVec3::splat(0.5), &inner, t), Some(true));
    }
}
