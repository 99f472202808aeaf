"""The furnished room of benches/radiance_compare.py: scenes/furnished-room.ron
and docs/furnished-room-points.csv, written from one description.

A 5 m × 2.7 m × 4 m room (walls ρ 0.5, ceiling 0.75, floor 0.3), two 0.6 m
square ceiling luminaires 1 mm below the ceiling, a table (top and four legs)
and a free-standing partition 2 m high between the luminaires' shadows. Every
face is a Quad in world coordinates, wound counter-clockwise seen from its
front (the room's faces inward, the solids' outward); faces resting on another
(legs and partition on the floor, leg tops under the table) are left out.

    python3 benches/radiance_compare.py --write-points
"""

import os
import random

import numpy as np

MATERIALS = {
    "wall": ((0.5, 0.5, 0.45), None),
    "ceiling": ((0.75, 0.75, 0.75), None),
    "floor": ((0.3, 0.22, 0.15), None),
    "table": ((0.45, 0.3, 0.18), None),
    "partition": ((0.3, 0.38, 0.55), None),
    "luminaire": ((0.8, 0.8, 0.8), (20.0, 20.0, 18.0)),
}
ROOM = ((0.0, 0.0, 0.0), (5.0, 2.7, 4.0))
# Solids: name, material, min, max, faces left out.
SOLIDS = [
    ("partition", "partition", (3.0, 0.0, 0.0), (3.1, 2.0, 2.4), {"-y", "-z"}),
    ("table top", "table", (0.8, 0.72, 1.4), (2.2, 0.76, 2.4), set()),
] + [
    (f"table leg {i + 1}", "table", (x, 0.0, z), (x + 0.06, 0.72, z + 0.06), {"-y", "+y"})
    for i, (x, z) in enumerate([(0.85, 1.45), (2.09, 1.45), (2.09, 2.29), (0.85, 2.29)])
]
# The partition stands against the wall z = 0, so its -z face is left out too.
LUMINAIRES = [((1.2, 1.7), (1.8, 2.3)), ((3.3, 1.7), (3.9, 2.3))]
LUMINAIRE_Y = 2.699
POINTS_BEFORE_DROP = 500
SEED = 2025


def box_faces(lo, hi, inward, skip=()):
    """The six faces of an axis-aligned box as (key, [4 corners]), wound so
    that the front faces out (or in)."""
    lo, hi = np.array(lo, float), np.array(hi, float)
    c = (lo + hi) / 2
    out = []
    for axis in range(3):
        for side, key in ((0, "-"), (1, "+")):
            k = key + "xyz"[axis]
            if k in skip:
                continue
            u, v = [a for a in range(3) if a != axis]
            val = hi[axis] if side else lo[axis]
            quad = []
            for (su, sv) in ((0, 0), (1, 0), (1, 1), (0, 1)):
                p = np.zeros(3)
                p[axis] = val
                p[u] = hi[u] if su else lo[u]
                p[v] = hi[v] if sv else lo[v]
                quad.append(p)
            n = np.cross(quad[1] - quad[0], quad[2] - quad[0])
            outward = np.dot(n, quad[0] - c) > 0
            if outward == inward:
                quad = quad[::-1]
            out.append((k, quad))
    return out


def faces():
    """(object name, material, corners) of every face."""
    out = []
    names = {"-y": "floor", "+y": "ceiling", "-x": "wall x=0", "+x": "wall x=5",
             "-z": "wall z=0", "+z": "wall z=4"}
    for k, q in box_faces(*ROOM, inward=True):
        mat = {"-y": "floor", "+y": "ceiling"}.get(k, "wall")
        out.append((names[k], mat, q))
    for name, mat, lo, hi, skip in SOLIDS:
        for k, q in box_faces(lo, hi, inward=False, skip=skip):
            out.append((f"{name} {k}", mat, q))
    for i, ((x0, z0), (x1, z1)) in enumerate(LUMINAIRES):
        y = LUMINAIRE_Y
        q = [np.array(p, float) for p in ((x0, y, z0), (x1, y, z0), (x1, y, z1), (x0, y, z1))]
        if np.cross(q[1] - q[0], q[2] - q[0])[1] > 0:
            q = q[::-1]
        out.append((f"luminaire {i + 1}", "luminaire", q))
    return out


def fmt(v):
    return "(" + ", ".join(f"{c:.6g}" for c in v) + ")"


def write_ron(path):
    lines = ["// A furnished room for benches/radiance_compare.py, written by",
             "// python3 benches/radiance_compare.py --write-points (benches/furnished_room.py).",
             "// 5 m x 2.7 m x 4 m; two 0.6 m ceiling luminaires 1 mm below the ceiling;",
             "// a table and a 2 m partition. Every face a Quad, front counter-clockwise.",
             "(", "    materials: {"]
    for name, (rho, le) in MATERIALS.items():
        e = f", emission: {fmt(le)}" if le else ""
        lines.append(f'        "{name}": (reflectance: {fmt(rho)}{e}),')
    lines.append("    },")
    lines.append("    objects: [")
    for name, mat, q in faces():
        lines.append(f'        (name: "{name}", material: "{mat}", shape: Quad([{", ".join(fmt(p) for p in q)}])),')
    lines += ["    ],",
              "    camera: (eye: (4.6, 1.6, 3.8), target: (1.5, 0.9, 0.6), fov_y_degrees: 60, width: 512, height: 384),",
              "    // The solve serves only the indirect light: views compute the direct",
              "    // light in every pixel and probe points gather it, so a uniform mesh this",
              "    // coarse is enough, and the solve stops at 0.5 % unshot, the ambient term",
              "    // standing for the rest, its weak reflector shots with fewer cells",
              "    // (docs/performance.md, \"The bundled scene's route\"). These are the",
              "    // built-in defaults, bar the element size. The meshing is left to the",
              "    // output: `render` and `probe` mesh uniformly, `solve --export`, whose",
              "    // vertices show the solve itself, refines adaptively from this size.",
              "    mesh: (element_size: 0.2),",
              "    solver: (residual: 0.005, seed: 0, shooter_cells: 32, full_cells_share: 0.1,",
              "             source_radiosity: Projected, fill_hidden: true),",
              "    shading: (view: PixelDirect(32), points: Gather(1024)),",
              "    metering: (grid: (10, 10)),",
              ")", ""]
    open(path, "w").write("\n".join(lines))


def ray_hits(o, d, fs):
    """Nearest (t, front?) of a ray against the faces' triangles."""
    best = (np.inf, None)
    for _, _, q in fs:
        for tri in ((q[0], q[1], q[2]), (q[0], q[2], q[3])):
            a, b, c = tri
            e1, e2 = b - a, c - a
            p = np.cross(d, e2)
            det = np.dot(e1, p)
            if abs(det) < 1e-12:
                continue
            s = o - a
            u = np.dot(s, p) / det
            qv = np.cross(s, e1)
            v = np.dot(d, qv) / det
            t = np.dot(e2, qv) / det
            if u < 0 or v < 0 or u + v > 1 or t <= 1e-9:
                continue
            if t < best[0]:
                best = (t, np.dot(np.cross(e1, e2), d) < 0)
    return best


def write_points(path):
    fs = faces()
    rng = random.Random(SEED)
    tris = []
    for name, mat, q in fs:
        if MATERIALS[mat][1]:
            continue
        for tri in ((q[0], q[1], q[2]), (q[0], q[2], q[3])):
            area = 0.5 * np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0]))
            tris.append((name, tri, area))
    total = sum(t[2] for t in tris)
    # Largest remainder: n_i ∝ A_i.
    quota = [POINTS_BEFORE_DROP * t[2] / total for t in tris]
    n = [int(x) for x in quota]
    for i in sorted(range(len(tris)), key=lambda i: quota[i] - n[i], reverse=True)[:POINTS_BEFORE_DROP - sum(n)]:
        n[i] += 1
    pts = []
    for (name, (a, b, c), area), k in zip(tris, n):
        if k == 0:
            continue
        normal = np.cross(b - a, c - a)
        normal /= np.linalg.norm(normal)
        # k equal cells of the unit square: rows of cells, one jittered sample each.
        rows = max(1, int(round(k ** 0.5)))
        per_row = [k // rows + (1 if r < k % rows else 0) for r in range(rows)]
        s0 = 0.0
        for cells in per_row:
            h = cells / k
            for j in range(cells):
                s = s0 + h * rng.random()
                t = (j + rng.random()) / cells
                p = a + s ** 0.5 * ((1 - t) * (b - a) + t * (c - a))
                pts.append((p, normal, area / k, name))
            s0 += h
    kept, dropped = [], 0
    for p, nrm, w, name in pts:
        lifted = p + 1e-4 * nrm
        inside = any(all(lo[i] < lifted[i] < hi[i] for i in range(3)) for _, _, lo, hi, _ in SOLIDS)
        t, front = ray_hits(p + 1e-6 * nrm, nrm, fs)
        if inside or (front is False):
            dropped += 1
            continue
        kept.append((p, nrm, w, name))
    area_kept = sum(k[2] for k in kept)
    with open(path, "w") as f:
        f.write(f"# {len(kept)} points stratified over the area of every non-emitting surface of\n"
                f"# scenes/furnished-room.ron ({POINTS_BEFORE_DROP} before dropping {dropped} inside a solid or\n"
                f"# behind a luminaire; visible area {area_kept:.6f} m²), seed {SEED}. Written by\n"
                f"# python3 benches/radiance_compare.py --write-points\n"
                f"# area_m2: the surface area each point stands for (the weight of its squared error).\n")
        f.write("x,y,z,nx,ny,nz,area_m2,surface\n")
        for p, nrm, w, name in kept:
            f.write(",".join(f"{c:.6f}" for c in p) + "," + ",".join(f"{c:.6f}" for c in nrm + 0.0)
                    + f",{w:.8f},{name}\n")
    print(f"wrote {path}: {len(kept)} points ({dropped} dropped), {area_kept:.3f} m²")


def write_all(root):
    write_ron(os.path.join(root, "scenes", "furnished-room.ron"))
    print("wrote scenes/furnished-room.ron")
    write_points(os.path.join(root, "docs", "furnished-room-points.csv"))
