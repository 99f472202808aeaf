//! Quadtrees over a piece's base cells: splitting with 2:1 balance, and turning
//! the leaves into elements and vertices.
//!
//! A cell at level ℓ is cell (i, j) of the piece's `nu·2^ℓ × nv·2^ℓ` grid in the
//! (u, v) parameter square; its children are the four cells (2i + dx, 2j + dy) of
//! level ℓ + 1, stored consecutively in the order (0, 0), (1, 0), (0, 1), (1, 1).
//! A piece's nodes are named by their integer coordinates on its finest grid
//! (level [`Piece::max_level`]), so a node keeps its key, and its vertex its
//! values, however the cells around it are split.

use super::{Element, Mesh, Piece, Vertex};
use glam::Vec2;
use std::collections::HashMap;

/// "No such vertex" in [`Element::midpoints`] and [`Element::centre`].
pub const NO_VERTEX: u32 = u32::MAX;
/// "A leaf" in [`Cell::children`].
pub const NO_CHILDREN: u32 = u32::MAX;
/// Deepest quadtree level: 4096² leaves per base cell.
pub const MAX_LEVEL: u8 = 12;

/// A quadtree cell.
#[derive(Clone, Copy, Debug)]
pub struct Cell {
    /// Index in [`Mesh::cells`] of the first of its four children, or
    /// [`NO_CHILDREN`] for a leaf.
    pub children: u32,
    /// For a leaf: its element's index (set when the mesh is assembled).
    pub element: u32,
}

impl Cell {
    /// A leaf with no element yet.
    pub const LEAF: Cell = Cell {
        children: NO_CHILDREN,
        element: u32::MAX,
    };
}

/// Key of node (x, y) of a piece's finest grid.
#[inline]
pub fn node_key(x: u32, y: u32) -> u64 {
    ((x as u64) << 32) | y as u64
}

/// The deepest level at which the node coordinates of a `nu × nv` piece still
/// fit in 32 bits.
pub fn max_level(nu: u32, nv: u32) -> u8 {
    let widest = nu.max(nv) as u64;
    (0..=MAX_LEVEL)
        .rev()
        .find(|&l| widest << l < u32::MAX as u64)
        .unwrap_or(0)
}

impl Piece {
    /// Shift from level-`level` node coordinates to finest-grid ones.
    #[inline]
    fn shift(&self, level: u8) -> u32 {
        (self.max_level - level) as u32
    }

    /// Key and (u, v) of node (x, y) of the level-`level` grid
    /// (`level` ≤ [`Piece::max_level`]). The apex row of a triangle is one node.
    pub fn node_at(&self, level: u8, x: u32, y: u32) -> (u64, Vec2) {
        let s = self.shift(level);
        let (fx, fy) = (x << s, y << s);
        let (w, h) = (self.nu << self.max_level, self.nv << self.max_level);
        if self.triangle && fy == h {
            return (node_key(0, h), Vec2::new(0.5, 1.0));
        }
        let uv = Vec2::new((fx as f64 / w as f64) as f32, (fy as f64 / h as f64) as f32);
        (node_key(fx, fy), uv)
    }

    /// (u, v) of a vertex's node.
    pub fn node_parameters(&self, key: u64) -> Vec2 {
        let (fx, fy) = ((key >> 32) as u32, key as u32);
        let (w, h) = (self.nu << self.max_level, self.nv << self.max_level);
        if self.triangle && fy == h {
            return Vec2::new(0.5, 1.0);
        }
        Vec2::new((fx as f64 / w as f64) as f32, (fy as f64 / h as f64) as f32)
    }

    /// Whether cell (i, j) of level `level` lies inside the piece.
    #[inline]
    fn holds(&self, level: u8, i: i64, j: i64) -> bool {
        i >= 0 && j >= 0 && i < ((self.nu as i64) << level) && j < ((self.nv as i64) << level)
    }
}

impl Mesh {
    /// The cell (i, j) of level `level` of piece `piece`, if the tree is split
    /// that deep there (`None` when a coarser leaf covers it, or outside).
    pub fn cell_at(&self, piece: u32, level: u8, i: i64, j: i64) -> Option<u32> {
        let pc = &self.pieces[piece as usize];
        if !pc.holds(level, i, j) {
            return None;
        }
        let (i, j) = (i as u32, j as u32);
        let mut c = pc.first_cell + (j >> level) * pc.nu + (i >> level);
        for k in (0..level).rev() {
            let first = self.cells[c as usize].children;
            if first == NO_CHILDREN {
                return None;
            }
            c = first + ((j >> k) & 1) * 2 + ((i >> k) & 1);
        }
        Some(c)
    }

    /// The leaf covering cell (i, j) of level `level` (which must be inside the
    /// piece): its level and cell.
    fn covering_leaf(&self, piece: u32, level: u8, i: u32, j: u32) -> (u8, u32, u32) {
        let pc = &self.pieces[piece as usize];
        let mut c = pc.first_cell + (j >> level) * pc.nu + (i >> level);
        for k in (0..level).rev() {
            let first = self.cells[c as usize].children;
            if first == NO_CHILDREN {
                let up = k + 1;
                return (level - up, i >> up, j >> up);
            }
            c = first + ((j >> k) & 1) * 2 + ((i >> k) & 1);
        }
        (level, i, j)
    }

    /// The element holding parameters `uv` of `piece`, and the local coordinates
    /// (s, t) ∈ [0, 1]² of `uv` in it.
    pub fn leaf_at(&self, piece: u32, uv: Vec2) -> (u32, f32, f32) {
        let pc = &self.pieces[piece as usize];
        let x = (uv.x.clamp(0.0, 1.0) * pc.nu as f32).min(pc.nu as f32 - 1e-4);
        let y = (uv.y.clamp(0.0, 1.0) * pc.nv as f32).min(pc.nv as f32 - 1e-4);
        let (i, j) = (x as u32, y as u32);
        let (mut s, mut t) = (x - i as f32, y - j as f32);
        let mut c = pc.first_cell + j * pc.nu + i;
        loop {
            let cell = self.cells[c as usize];
            if cell.children == NO_CHILDREN {
                return (cell.element, s, t);
            }
            s *= 2.0;
            t *= 2.0;
            let dx = (s >= 1.0) as u32;
            let dy = (t >= 1.0) as u32;
            s -= dx as f32;
            t -= dy as f32;
            c = cell.children + dy * 2 + dx;
        }
    }

    /// Splits leaf (i, j) of level `level` of `piece` into four, first splitting
    /// coarser edge neighbours so that neighbours stay at most one level apart.
    /// Returns how many leaves were split (0 if it is not a leaf or is at the
    /// piece's deepest level). Elements and vertices are stale until
    /// [`Mesh::assemble`].
    pub fn split_cell(&mut self, piece: u32, level: u8, i: u32, j: u32) -> usize {
        let Some(c) = self.cell_at(piece, level, i as i64, j as i64) else {
            return 0;
        };
        if self.cells[c as usize].children != NO_CHILDREN
            || level >= self.pieces[piece as usize].max_level
        {
            return 0;
        }
        let mut splits = 0;
        for (di, dj) in [(0i64, -1i64), (1, 0), (0, 1), (-1, 0)] {
            let (ni, nj) = (i as i64 + di, j as i64 + dj);
            if !self.pieces[piece as usize].holds(level, ni, nj) {
                continue;
            }
            while self.cell_at(piece, level, ni, nj).is_none() {
                let (l2, i2, j2) = self.covering_leaf(piece, level, ni as u32, nj as u32);
                splits += self.split_cell(piece, l2, i2, j2);
            }
        }
        let first = self.cells.len() as u32;
        self.cells.extend([Cell::LEAF; 4]);
        self.cells[c as usize].children = first;
        splits + 1
    }

    /// Rebuilds every piece's elements and vertices from its quadtree (piece
    /// order, base nodes first, then nodes in the order the leaves meet them),
    /// with areas and area weights, and the patches' areas.
    pub fn assemble(&mut self) {
        self.elements.clear();
        self.vertices.clear();
        for pi in 0..self.pieces.len() {
            self.assemble_piece(pi as u32);
        }
        for patch in &mut self.patches {
            patch.area = self.pieces[patch.pieces.start as usize..patch.pieces.end as usize]
                .iter()
                .map(|p| p.area)
                .sum();
        }
    }

    /// Appends one piece's vertices and elements (see [`Mesh::assemble`]).
    pub(super) fn assemble_piece(&mut self, piece_index: u32) {
        let mut piece = self.pieces[piece_index as usize].clone();
        piece.first_vertex = self.vertices.len() as u32;
        piece.first_element = self.elements.len() as u32;
        let mut nodes: HashMap<u64, u32> = HashMap::new();
        let (nu, nv) = (piece.nu, piece.nv);
        for j in 0..=nv {
            let row = if piece.triangle && j == nv { 1 } else { nu + 1 };
            for i in 0..row {
                // Base nodes are placed from i/nu, j/nv as they always were, so a
                // uniform mesh is bit-identical to the grid it replaces.
                let (u, v) = (i as f32 / nu as f32, j as f32 / nv as f32);
                let (key, _) = piece.node_at(0, i, j);
                nodes.insert(key, self.vertices.len() as u32);
                self.vertices.push(Vertex {
                    position: piece.point(if row == 1 { 0.5 } else { u }, v),
                    piece: piece_index,
                    area_weight: 0.0,
                    node: key,
                });
            }
        }
        debug_assert_eq!(
            self.vertices.len() as u32 - piece.first_vertex,
            piece.base_vertex_count()
        );
        for j in 0..nv {
            for i in 0..nu {
                let root = piece.first_cell + j * nu + i;
                self.assemble_cell(&piece, piece_index, root, 0, i, j, false, &mut nodes);
            }
        }
        piece.vertex_total = self.vertices.len() as u32 - piece.first_vertex;
        piece.element_count = self.elements.len() as u32 - piece.first_element;
        let mut area = 0.0;
        for e in piece.first_element as usize..self.elements.len() {
            let element = self.elements[e];
            let tri_area = |vertices: &[Vertex], t: &[u32; 3]| {
                let pos = |k: u32| vertices[k as usize].position;
                0.5 * (pos(t[1]) - pos(t[0]))
                    .cross(pos(t[2]) - pos(t[0]))
                    .length()
            };
            let element_area = if element.is_plain() && !element.anti_diagonal {
                // The two triangles (0,1,2) and (0,2,3), summed as the uniform
                // grid always summed them.
                let vs = element.vertices;
                let a1 = tri_area(&self.vertices, &[vs[0], vs[1], vs[2]]);
                let a2 = tri_area(&self.vertices, &[vs[0], vs[2], vs[3]]);
                for (k, w) in [(0, a1 + a2), (1, a1), (2, a1 + a2), (3, a2)] {
                    self.vertices[vs[k] as usize].area_weight += w / 3.0;
                }
                a1 + a2
            } else {
                let mut sum = 0.0;
                for t in element.triangles().as_slice() {
                    let a = tri_area(&self.vertices, t);
                    for &k in t {
                        self.vertices[k as usize].area_weight += a / 3.0;
                    }
                    sum += a;
                }
                sum
            };
            self.elements[e].area = element_area;
            area += element_area;
        }
        piece.area = area;
        self.pieces[piece_index as usize] = piece;
    }

    /// Appends the leaves under cell `c` (cell (i, j) of level `level`).
    #[allow(clippy::too_many_arguments)]
    fn assemble_cell(
        &mut self,
        piece: &Piece,
        piece_index: u32,
        c: u32,
        level: u8,
        i: u32,
        j: u32,
        anti_diagonal: bool,
        nodes: &mut HashMap<u64, u32>,
    ) {
        let cell = self.cells[c as usize];
        if cell.children != NO_CHILDREN {
            for k in 0..4u32 {
                let (dx, dy) = (k & 1, k >> 1);
                self.assemble_cell(
                    piece,
                    piece_index,
                    cell.children + k,
                    level + 1,
                    2 * i + dx,
                    2 * j + dy,
                    dx != dy,
                    nodes,
                );
            }
            return;
        }
        let mut vertex = |mesh: &mut Mesh, level: u8, x: u32, y: u32| -> u32 {
            let (key, uv) = piece.node_at(level, x, y);
            *nodes.entry(key).or_insert_with(|| {
                mesh.vertices.push(Vertex {
                    position: piece.point(uv.x, uv.y),
                    piece: piece_index,
                    area_weight: 0.0,
                    node: key,
                });
                mesh.vertices.len() as u32 - 1
            })
        };
        let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
            .map(|(x, y)| vertex(self, level, x, y));
        // A T-vertex sits on edge k when the neighbour across it is split.
        let across = [(0i64, -1i64), (1, 0), (0, 1), (-1, 0)];
        let edge_mid = [(1, 0), (2, 1), (1, 2), (0, 1)];
        let mut midpoints = [NO_VERTEX; 4];
        for k in 0..4 {
            let (ni, nj) = (i as i64 + across[k].0, j as i64 + across[k].1);
            let split = self
                .cell_at(piece_index, level, ni, nj)
                .is_some_and(|n| self.cells[n as usize].children != NO_CHILDREN);
            if split {
                let (mx, my) = edge_mid[k];
                midpoints[k] = vertex(self, level + 1, 2 * i + mx, 2 * j + my);
            }
        }
        let centre = if midpoints.iter().any(|&m| m != NO_VERTEX) {
            vertex(self, level + 1, 2 * i + 1, 2 * j + 1)
        } else {
            NO_VERTEX
        };
        self.cells[c as usize].element = self.elements.len() as u32;
        self.elements.push(Element {
            piece: piece_index,
            vertices: corners,
            area: 0.0,
            level,
            cell: [i, j],
            anti_diagonal,
            midpoints,
            centre,
        });
    }

    /// A copy of this mesh with the given elements split (and whatever balance
    /// needs), reassembled; and where each of this mesh's vertices went in it
    /// (`old_to_new[v]`). Vertices are never removed by splitting.
    pub fn refined(&self, split: &[u32]) -> (Mesh, Vec<u32>) {
        let (mesh, old_to_new, _, _) = self.refined_within(split, usize::MAX);
        (mesh, old_to_new)
    }

    /// [`Mesh::refined`], splitting in the given order only while the element
    /// count stays ≤ `max_elements`. Also returns the number of leaves split
    /// (balance included) and whether the limit stopped it.
    pub fn refined_within(
        &self,
        split: &[u32],
        max_elements: usize,
    ) -> (Mesh, Vec<u32>, usize, bool) {
        let mut mesh = self.clone();
        let mut leaves = self.elements.len();
        let mut splits = 0;
        let mut full = false;
        for &e in split {
            let el = self.elements[e as usize];
            let mark = mesh.cells.len();
            let n = mesh.split_cell(el.piece, el.level, el.cell[0], el.cell[1]);
            if leaves + 3 * n > max_elements {
                // Undo this split and its balance splits: every cell they made
                // lies at or past `mark`.
                for cell in &mut mesh.cells[..mark] {
                    if cell.children != NO_CHILDREN && cell.children as usize >= mark {
                        cell.children = NO_CHILDREN;
                    }
                }
                mesh.cells.truncate(mark);
                full = true;
                break;
            }
            leaves += 3 * n;
            splits += n;
        }
        mesh.assemble();
        debug_assert_eq!(mesh.elements.len(), leaves);
        let index: HashMap<(u32, u64), u32> = mesh
            .vertices
            .iter()
            .enumerate()
            .map(|(k, v)| ((v.piece, v.node), k as u32))
            .collect();
        let old_to_new = self
            .vertices
            .iter()
            .map(|v| index[&(v.piece, v.node)])
            .collect();
        (mesh, old_to_new, splits, full)
    }

    /// The length of an element's longest edge, metres.
    pub fn element_extent(&self, element: u32) -> f32 {
        let e = &self.elements[element as usize];
        let p = e.vertices.map(|k| self.vertices[k as usize].position);
        (0..4)
            .map(|k| p[k].distance(p[(k + 1) % 4]))
            .fold(0.0, f32::max)
    }
}
