#!/usr/bin/env python3
"""An independent check of the Cornell box's irradiance with Mitsuba 3.

    python3 benches/mitsuba_compare.py points        # Mitsuba E at the 573 points (35 min
            [--spp 524288] [--batch 1024]            #  of one core: 735 CPU s; 2^19 paths)
            [--out docs/mitsuba-cornell-reference.csv]
    diffusor probe scenes/cornell-box.ron --points docs/meshing-cornell-points.csv \
            -o /tmp/diffusor.csv --threads 1 -q
    python3 benches/mitsuba_compare.py rtrace --ad 2048 --out /tmp/rtrace.csv   # optional
    python3 benches/mitsuba_compare.py compare --diffusor /tmp/diffusor.csv [/tmp/rtrace.csv]
            [--mitsuba docs/mitsuba-cornell-reference.csv] [--per-face]
    diffusor render scenes/cornell-box.ron -o /tmp/d128.png --hdr /tmp/d128.exr \
            --width 128 --height 128 --threads 1 -q
    python3 benches/mitsuba_compare.py image --diffusor-image /tmp/d128.exr \
            [--size 128] [--ref-spp 4096] [--spp 1,4,16,64,256,1024] [--out-dir /tmp]
    python3 benches/mitsuba_compare.py score --ref /tmp/mitsuba-cornell-4096spp.npy \
            --mask /tmp/mitsuba-cornell-mask.npy --ref-noise 0.2 /tmp/d128.exr   # more images

Run from anywhere (paths are relative to the repository). Needs Mitsuba 3 and
numpy (`pip install mitsuba numpy`; measured with Mitsuba 3.9.1, Dr.Jit
1.5.0) and, for the default `llvm_ad_rgb` variant, an LLVM shared library new
enough for Dr.Jit's kernels: Debian 12's libLLVM 14 and 15 abort ("Cannot
select: fmaximum"), `apt-get install libllvm19` works; the script uses
/usr/lib/x86_64-linux-gnu/libLLVM-19.so when DRJIT_LIBLLVM_PATH is not set.
`--variant scalar_rgb` needs no LLVM but is untested here and far slower.
`rtrace` needs pyradiance (benches/radiance_compare.py's converter).
Every run is restricted to one worker thread: `drjit.set_thread_count(1)`
before the variant's first kernel (the nanothread pool that runs the LLVM
kernels); `ps -L` shows one busy thread.

Scene: the RON's Quad / Polygon objects (world coordinates = listed values x
the object's `scale`, + `translate`) become one Mitsuba mesh each, in the
RON's vertex order (triangles (v0 v1 v2)(v0 v2 v3)..., as diffusor's ray
caster splits them), flat face normals: Mitsuba's geometric normal is
(v1 - v0) x (v2 - v0), i.e. the front is the side from which the vertices run
counter-clockwise, the RON's convention (checked below against the points'
normals). Materials: Mitsuba `diffuse` (one-sided: its back reflects nothing,
as diffusor's surfaces) of the RON's RGB reflectance; an emitter also gets an
`area` emitter of radiance Le (RGB, W sr^-1 m^-2; Mitsuba's area emitter is
one-sided: it emits only from the front), so the light is a Lambertian
reflector of its reflectance on its front and emits only there, as diffusor's.

Estimator (the `points` command), per point x with normal n, lifted LIFT_M
along n (the points lie on their surface):
  E(x) = E_direct + E_indirect, one sample of each per path:
  - E_direct: Mitsuba's emitter sampling, `scene.sample_emitter_direction`
    (a point on the light uniform by area, a shadow ray), times cos(n, d);
  - E_indirect: a cosine-distributed direction d (pdf cos/pi), the incoming
    radiance along it from Mitsuba's own `path` integrator
    (`integrator.sample(scene, sampler, ray)`, max_depth = -1: no depth limit,
    Russian roulette from depth `rr_depth` 5, unbiased), minus the emission of
    the first surface it meets (that light is E_direct's), times pi.
  Nothing of diffusor is used (no mesh, ray caster or sampler): Mitsuba's
  ray intersection (not diffusor's BVH), its independent (PCG32) sampler, its BSDF
  and emitter sampling, its MIS at the later bounces.
  Standard error per point from the sample variance of the per-path sums
  (E_direct + E_indirect); the batch-to-batch spread is reported too as a
  check that the batches' random streams are independent.
"""

import argparse
import csv
import math
import os
import re
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import radiance_compare  # noqa: E402  (the RON scene reader both benches share)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LUM = np.array([0.2126, 0.7152, 0.0722])
LIFT_M = 1e-5


def parse_ron(path):
    """Materials, faces (world-coordinate polygons) and camera of a RON scene
    made of Quad / Polygon objects with an optional scale / translate: the
    faces as benches/radiance_compare.py reads them, plus the camera."""
    materials, faces = radiance_compare.parse_ron(path)
    text = re.sub(r"//[^\n]*", "", open(path).read())
    cam = {}
    cm = re.search(r"camera:\s*\((.*?)\)\s*,\s*mesh:", text, re.S) or re.search(r"camera:\s*\((.*)", text, re.S)
    if cm:
        body = cm.group(1)
        for key in ("eye", "target", "up"):
            v = re.search(key + r":\s*\(([^)]*)\)", body)
            if v is None and key == "up":
                cam[key] = (0.0, 1.0, 0.0)      # the scene format's default
                continue
            cam[key] = tuple(float(c) for c in v.group(1).split(","))
        for key in ("fov_y_degrees", "width", "height"):
            v = re.search(key + r":\s*([0-9.eE+-]+)", body)
            cam[key] = float(v.group(1))
    return materials, faces, cam


def face_normal(pts):
    p = np.array(pts)
    n = np.cross(p[1] - p[0], p[2] - p[0])
    return n / np.linalg.norm(n)


def init_mitsuba(variant):
    # drjit's LLVM backend needs LLVM >= 17 here: Debian 12's libLLVM 14 and 15
    # fail to select the `fmaximum` node Mitsuba 3.9's kernels contain. Point
    # it at Debian's libllvm19 (apt-get install libllvm19) unless told otherwise.
    llvm19 = "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"
    if "DRJIT_LIBLLVM_PATH" not in os.environ and os.path.exists(llvm19):
        os.environ["DRJIT_LIBLLVM_PATH"] = llvm19
    import drjit as dr
    dr.set_thread_count(1)          # before any kernel: one worker thread
    import mitsuba as mi
    mi.set_variant(variant)
    mi.set_log_level(mi.LogLevel.Warn)
    return dr, mi


def build_scene(mi, ron, workdir, sensor=None, integrator=None):
    """A Mitsuba scene dict of the RON's faces (one OBJ per face, written to workdir)."""
    materials, faces, cam = parse_ron(ron)
    d = {"type": "scene"}
    for k, (name, mat, pts) in enumerate(faces):
        rho, le = materials[mat]
        fn = os.path.join(workdir, f"face{k}.obj")
        with open(fn, "w") as f:
            for p in pts:
                f.write("v %.9g %.9g %.9g\n" % p)
            for i in range(1, len(pts) - 1):
                f.write(f"f 1 {i + 1} {i + 2}\n")
        shape = {"type": "obj", "filename": fn, "face_normals": True,
                 "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(rho)}}}
        if any(c > 0 for c in le):
            shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": list(le)}}
        d[f"face{k}"] = shape
    if sensor is not None:
        d["sensor"] = sensor
    if integrator is not None:
        d["integrator"] = integrator
    return mi.load_dict(d), faces, materials, cam


def read_points(path):
    rows = [r for r in csv.reader(l for l in open(path) if not l.startswith("#"))]
    head, rows = rows[0], rows[1:]
    ix = {h: i for i, h in enumerate(head)}
    P = np.array([[float(r[ix[c]]) for c in ("x", "y", "z")] for r in rows])
    N = np.array([[float(r[ix[c]]) for c in ("nx", "ny", "nz")] for r in rows])
    A = np.array([float(r[ix["area_m2"]]) for r in rows]) if "area_m2" in ix else np.ones(len(rows))
    S = [r[ix["surface"]] for r in rows] if "surface" in ix else [""] * len(rows)
    return P, N, A, S


def read_irradiance(path):
    rows = list(csv.DictReader(l for l in open(path) if not l.startswith("#")))
    E = np.array([[float(r[c]) for c in ("E_r", "E_g", "E_b")] for r in rows])
    se = None
    if "se_r" in rows[0]:
        se = np.array([[float(r[c]) for c in ("se_r", "se_g", "se_b")] for r in rows])
    P = np.array([[float(r[c]) for c in ("x", "y", "z")] for r in rows])
    return P, E, se


def mitsuba_points(a):
    dr, mi = init_mitsuba(a.variant)
    ron = os.path.join(ROOT, a.scene)
    P, N, A, S = read_points(os.path.join(ROOT, a.points))
    with tempfile.TemporaryDirectory() as wd:
        scene, faces, materials, _ = build_scene(mi, ron, wd)
    # Orientation check: each point's normal is its face's front normal.
    fn = {name: face_normal(pts) for name, _, pts in faces}
    bad = [i for i, s in enumerate(S) if s in fn and np.dot(fn[s], N[i]) < 0.999]
    if bad:
        raise SystemExit(f"{len(bad)} points' normals do not match their face's front normal")
    print(f"orientation: all {len(S)} point normals match their face's (v1-v0)x(v2-v0)", file=sys.stderr)

    integ = mi.load_dict({"type": "path", "max_depth": a.max_depth, "rr_depth": a.rr_depth})
    sampler = mi.load_dict({"type": "independent"})
    npts = len(P)
    B = a.batch                               # paths per point per batch
    lanes = npts * B
    nbatch = max(1, a.spp // B)
    idx = dr.arange(mi.UInt32, lanes) % npts
    Pl = P + N * a.lift
    p = dr.gather(mi.Point3f, mi.Point3f(*[mi.Float(Pl[:, k]) for k in range(3)]), idx)
    n = dr.gather(mi.Vector3f, mi.Vector3f(*[mi.Float(N[:, k]) for k in range(3)]), idx)
    s1 = np.zeros((npts, 3))          # sums over paths
    s2 = np.zeros((npts, 3))          # sums of squares (per channel)
    s2y = np.zeros(npts)              # sums of squares of luminance
    bmeans = []                       # per-batch means (npts, 3)
    sd1 = np.zeros((npts, 3))         # direct part alone, sums
    t0 = time.process_time()
    w0 = time.time()
    for b in range(nbatch):
        sampler.seed(a.seed * 1000003 + b, lanes)
        it = dr.zeros(mi.Interaction3f, lanes)
        it.p = p
        it.n = n
        it.t = mi.Float(0.0)
        ds, w = scene.sample_emitter_direction(it, sampler.next_2d(), True)
        cosd = dr.dot(n, ds.d)
        ed = w * dr.select(cosd > 0, cosd, 0.0)
        frame = mi.Frame3f(n)
        d = frame.to_world(mi.warp.square_to_cosine_hemisphere(sampler.next_2d()))
        ray = mi.Ray3f(p, d)
        L, valid, _ = integ.sample(scene, sampler, ray)
        si = scene.ray_intersect(ray)
        le = si.emitter(scene).eval(si, si.is_valid())
        ei = dr.pi * (mi.Color3f(L) - le)
        e = ed + ei
        dr.eval(e, ed)
        E = np.array(e).reshape(3, B, npts) if np.array(e).shape[0] == 3 else np.array(e).T.reshape(3, B, npts)
        Ed = np.array(ed)
        Ed = Ed.reshape(3, B, npts) if Ed.shape[0] == 3 else Ed.T.reshape(3, B, npts)
        s1 += E.sum(axis=1).T
        s2 += (E ** 2).sum(axis=1).T
        Y = np.tensordot(LUM, E, axes=1)          # (B, npts)
        s2y += (Y ** 2).sum(axis=0)
        sd1 += Ed.sum(axis=1).T
        bmeans.append(E.mean(axis=1).T)
        if a.progress and (b + 1) % max(1, nbatch // 16) == 0:
            print(f"  batch {b + 1}/{nbatch}: {time.process_time() - t0:.1f} CPU s, "
                  f"{time.time() - w0:.1f} wall s", file=sys.stderr)
    cpu = time.process_time() - t0
    wall = time.time() - w0
    n_paths = nbatch * B
    mean = s1 / n_paths
    var = np.maximum(s2 / n_paths - mean ** 2, 0.0) * n_paths / (n_paths - 1)
    se = np.sqrt(var / n_paths)
    ym = mean @ LUM
    yvar = np.maximum(s2y / n_paths - ym ** 2, 0.0) * n_paths / (n_paths - 1)
    yse = np.sqrt(yvar / n_paths)
    bm = np.array(bmeans)                          # (nbatch, npts, 3)
    if nbatch > 1:
        bse = (bm @ LUM).std(axis=0, ddof=1) / math.sqrt(nbatch)
        ratio = np.median(bse / np.maximum(yse, 1e-30))
    else:
        ratio = float("nan")
    print(f"{npts} points x {n_paths} paths ({nbatch} batches of {B}), variant {a.variant}, "
          f"max_depth {a.max_depth}, rr_depth {a.rr_depth}: {cpu:.1f} CPU s, {wall:.1f} wall s", file=sys.stderr)
    rel = yse / ym
    print(f"noise (se of Y / Y) per point: median {np.median(rel) * 100:.3f} %, max {rel.max() * 100:.3f} %, "
          f"area-weighted RMS {math.sqrt(np.sum(A * rel ** 2) / A.sum()) * 100:.3f} %; "
          f"batch-spread / per-path se, median: {ratio:.3f}", file=sys.stderr)
    print(f"direct fraction of Y: median {np.median((sd1 / n_paths) @ LUM / ym):.3f}", file=sys.stderr)
    out = os.path.join(ROOT, a.out) if not os.path.isabs(a.out) else a.out
    with open(out, "w") as f:
        f.write("x,y,z,nx,ny,nz,E_r,E_g,E_b,se_r,se_g,se_b,status,distance_m\n")
        for i in range(npts):
            vals = list(P[i]) + list(N[i])
            f.write(",".join("%.6g" % v for v in vals) + "," +
                    ",".join("%.8g" % v for v in mean[i]) + "," +
                    ",".join("%.6g" % v for v in se[i]) + ",ok,0\n")
    print(f"wrote {out}", file=sys.stderr)


GROUPS = [
    ("floor", lambda s: s == "floor"),
    ("ceiling", lambda s: s == "ceiling"),
    ("back wall", lambda s: s == "back wall"),
    ("left wall (red)", lambda s: s.startswith("left wall")),
    ("right wall (green)", lambda s: s.startswith("right wall")),
    ("short block top", lambda s: s == "short block top"),
    ("short block sides", lambda s: s.startswith("short block side")),
    ("tall block top", lambda s: s == "tall block top"),
    ("tall block sides", lambda s: s.startswith("tall block side")),
    ("all surfaces", lambda s: True),
]


def assign_surfaces(P, N, faces):
    """Each point's face: the one with a triangle (v0 vk vk+1, as the mesh
    is built; the red wall is not planar) whose plane holds the point (within
    0.1 mm), with the same normal, containing it; checked against the points
    file's own `surface` column."""
    out = []
    for p, n in zip(P, N):
        best = None
        for name, _, pts in faces:
            q = np.array(pts)
            for k in range(1, len(q) - 1):
                t = q[[0, k, k + 1]]
                fn = face_normal(t)
                if np.dot(fn, n) < 0.99999 or abs(np.dot(p - t[0], fn)) > 1e-4:
                    continue
                if all(np.dot(np.cross(t[(j + 1) % 3] - t[j], p - t[j]), fn) >= -1e-9 for j in range(3)):
                    best = name
            if best:
                break
        out.append(best)
    return out


def y_se(se):
    """Standard error of luminance from per-channel errors: the upper bound
    sum_c k_c se_c (a path's channels are correlated), as radiance_compare.py."""
    return se @ LUM


def diff_table(Yx, sx, Ym, sm, A, S):
    """Per group: area-weighted mean of Yx/Ym - 1 with its noise standard
    error, the scatter standard error, chi^2 per point, n."""
    d = Yx / Ym - 1.0
    sd = np.sqrt((sx / Ym) ** 2 + (Yx * sm / Ym ** 2) ** 2)
    rows = []
    for gname, pred in GROUPS:
        m = np.array([pred(s) for s in S])
        w = A[m]
        mean = np.sum(w * d[m]) / w.sum()
        se = math.sqrt(np.sum(w ** 2 * sd[m] ** 2)) / w.sum()
        scatter = d[m].std(ddof=1) / math.sqrt(m.sum())
        chi2 = np.mean(((d[m] - mean) / sd[m]) ** 2)
        rows.append((gname, int(m.sum()), mean, se, scatter, chi2))
    return rows


def rel_rms(Yx, sx, Ym, sm, A):
    """Area-weighted relative RMS of luminance, raw and with both sides' noise
    subtracted: sqrt(max(0, sum w (Yx-Ym)^2 - N) / (sum w Ym^2 - Nm)),
    N = sum w (sx^2 + sm^2), Nm = sum w sm^2 (radiance_compare.py's measure)."""
    num = np.sum(A * (Yx - Ym) ** 2)
    den = np.sum(A * Ym ** 2)
    noise = np.sum(A * (sx ** 2 + sm ** 2))
    return math.sqrt(num / den), math.sqrt(max(0.0, num - noise) / (den - np.sum(A * sm ** 2))), \
        math.sqrt(noise / den)


def compare(a):
    P, N, A, S = read_points(os.path.join(ROOT, a.points))
    _, faces, _ = parse_ron(os.path.join(ROOT, a.scene))
    S2 = assign_surfaces(P, N, faces)
    mismatch = sum(1 for x, y in zip(S, S2) if x and x != y)
    print(f"surface assignment by position and normal: {sum(s is not None for s in S2)}/{len(S2)} points, "
          f"{mismatch} differ from the points file's `surface` column")
    S = [y if y else x for x, y in zip(S, S2)]
    Pm, Em, sem = read_irradiance(os.path.join(ROOT, a.mitsuba))
    Pr, Er, ser = read_irradiance(os.path.join(ROOT, a.reference))
    assert np.abs(Pm - P).max() < 1e-5 and np.abs(Pr - P).max() < 1e-5
    Ym, sm = Em @ LUM, y_se(sem)
    Yr, sr = Er @ LUM, y_se(ser)
    cols = [("reference", Yr, sr)]
    for path in a.diffusor:
        Pd, Ed, sed = read_irradiance(path)
        assert np.abs(Pd - P).max() < 1e-5
        cols.append((os.path.basename(path), Ed @ LUM, np.zeros(len(P)) if sed is None else y_se(sed)))
    print(f"Mitsuba noise (se_Y/Y, upper bound): median {np.median(sm / Ym) * 100:.3f} %, "
          f"reference: median {np.median(sr / Yr) * 100:.3f} %")
    tabs = [diff_table(Y, s, Ym, sm, A, S) for _, Y, s in cols]
    head = "| surface | points | " + " | ".join(f"{c[0]} vs Mitsuba" for c in cols) + " |"
    print("\nmean relative difference of luminance irradiance, area-weighted, ± noise standard error "
          "[scatter standard error; chi^2 per point about the mean]\n")
    print(head)
    print("|---|---|" + "---|" * len(cols))
    for k, (gname, n, *_rest) in enumerate(tabs[0]):
        cells = []
        for t in tabs:
            _, _, mean, se, scatter, chi2 = t[k]
            cells.append(f"{mean * 100:+.3f} % ± {se * 100:.3f} % [{scatter * 100:.3f} %; χ² {chi2:.2f}]")
        print(f"| {gname} | {n} | " + " | ".join(cells) + " |")
    print("\narea-weighted relative RMS of luminance vs Mitsuba (raw / noise-subtracted / noise level)\n")
    for (name, Y, s) in cols:
        raw, corr, noise = rel_rms(Y, s, Ym, sm, A)
        print(f"| {name} | {raw * 100:.3f} % | {corr * 100:.3f} % | {noise * 100:.3f} % |")
    if a.per_face:
        print("\nper face\n")
        names = []
        for s in S:
            if s not in names:
                names.append(s)
        for name in names:
            m = np.array([s == name for s in S])
            cells = []
            for _, Y, s in cols:
                d = Y[m] / Ym[m] - 1
                sd = np.sqrt((s[m] / Ym[m]) ** 2 + (Y[m] * sm[m] / Ym[m] ** 2) ** 2)
                cells.append(f"{d.mean() * 100:+.3f} % ± {math.sqrt(np.sum(sd ** 2)) / m.sum() * 100:.3f} %")
            print(f"| {name} | {m.sum()} | " + " | ".join(cells) + " |")


def image_setup(a, dr, mi, wd, width, height):
    _, _, cam = parse_ron(os.path.join(ROOT, a.scene))
    sensor = {
        "type": "perspective", "fov_axis": "y", "fov": cam["fov_y_degrees"],
        "near_clip": 1e-3, "far_clip": 100.0,
        "to_world": mi.ScalarTransform4f().look_at(origin=cam["eye"], target=cam["target"], up=cam["up"]),
        "sampler": {"type": "independent"},
        "film": {"type": "hdrfilm", "width": width, "height": height, "pixel_format": "rgb",
                 "rfilter": {"type": "box"}},
    }
    integ = {"type": "path", "max_depth": -1, "rr_depth": 5, "hide_emitters": False}
    scene, faces, _, _ = build_scene(mi, os.path.join(ROOT, a.scene), wd, sensor, integ)
    return scene, faces, cam


def interior_mask(dr, mi, scene, width, height, sub=4):
    """Pixels away from edges: every one of sub x sub sample positions in the
    pixel and in its 8 neighbours sees the same shape (the background counts
    as a shape), so no geometric edge falls in or next to the pixel; and not
    the emitter (its Le ≈ 60x the walls' radiance would dominate the RMS and
    has no noise to speak of)."""
    sensor = scene.sensors()[0]
    n = width * height * sub * sub
    i = dr.arange(mi.UInt32, n)
    px = i % (width * sub)
    py = i // (width * sub)
    pos = mi.Point2f((mi.Float(px) + 0.5) / (width * sub), (mi.Float(py) + 0.5) / (height * sub))
    ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
    si = scene.ray_intersect(ray)
    sid = np.full(n, -1, dtype=np.int64)        # the shape each sample sees, -1: none
    valid = np.array(si.is_valid())
    for k, s in enumerate(scene.shapes()):
        sid[np.array(si.shape == mi.ShapePtr(s)) & valid] = k
    sid = sid.reshape(height, sub, width, sub).transpose(0, 2, 1, 3).reshape(height, width, sub * sub)
    same = np.all(sid == sid[:, :, :1], axis=2)
    first = sid[:, :, 0]
    ok = same.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            sh = np.roll(np.roll(first, dy, 0), dx, 1)
            shs = np.roll(np.roll(same, dy, 0), dx, 1)
            ok &= (sh == first) & shs
    ok[0, :] = ok[-1, :] = ok[:, 0] = ok[:, -1] = False
    for k, s in enumerate(scene.shapes()):
        if s.is_emitter():
            ok &= first != k
    return ok


def render(dr, mi, scene, spp, seed):
    img = mi.render(scene, spp=spp, seed=seed)
    dr.eval(img)
    return np.array(img, dtype=np.float64)


def render_many(dr, mi, scene, spp, seed0, pass_spp):
    """spp samples per pixel as the mean of passes of at most pass_spp (one
    LLVM wavefront holds width x height x spp lanes)."""
    k = max(1, spp // pass_spp)
    acc = None
    for j in range(k):
        im = render(dr, mi, scene, min(spp, pass_spp), seed0 + j)
        acc = im if acc is None else acc + im
    return acc / k


def image_error(Y, Yref, mask, ref_noise2=0.0):
    """Relative RMS of luminance over the mask, sqrt(sum (Y - Yref)^2 / sum Yref^2),
    raw and with the reference's noise^2 (same measure) subtracted; and the
    per-pixel relative RMS sqrt(mean ((Y - Yref) / Yref)^2)."""
    den = np.mean(Yref[mask] ** 2)
    raw2 = np.mean((Y - Yref)[mask] ** 2) / den
    m = mask & (Yref > 0)
    pp = math.sqrt(np.mean(((Y - Yref)[m] / Yref[m]) ** 2))
    return math.sqrt(raw2), math.sqrt(max(0.0, raw2 - ref_noise2)), pp


def load_image(mi, path):
    """Linear RGB (H, W, 3) from .npy, or .exr (float: diffusor render --hdr
    X.exr) converted in a child process with Mitsuba's default thread pool:
    with a one-thread pool Mitsuba's OpenEXR reader hangs. An .hdr (RGBE)
    reads, but diffusor's encoder truncates the 8-bit mantissas and Mitsuba's
    decoder adds no half step: -0.54 % in mean luminance on the Cornell image
    (R -0.24 %, G -0.65 %, B -1.2 %), so do not use it for a bias."""
    import subprocess
    if path.endswith(".npy"):
        return np.load(path)
    if path.endswith(".exr"):
        with tempfile.TemporaryDirectory() as wd:
            out = os.path.join(wd, "img.npy")
            code = ("import sys, numpy as np, mitsuba as mi; mi.set_variant('scalar_rgb'); "
                    "np.save(sys.argv[2], np.array(mi.Bitmap(sys.argv[1]), dtype=np.float64)[:, :, :3])")
            subprocess.run([sys.executable, "-c", code, path, out], check=True)
            return np.load(out)
    print(f"warning: {path}: RGBE quantisation biases it low (see load_image)", file=sys.stderr)
    return np.array(mi.Bitmap(path), dtype=np.float64)[:, :, :3]


def write_png(path, rgb8):
    """A minimal 8-bit RGB PNG writer (no PIL / matplotlib here)."""
    import struct
    import zlib
    h, w, _ = rgb8.shape
    raw = b"".join(b"\x00" + rgb8[y].tobytes() for y in range(h))

    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def error_figure(path, ref, img, mask, scale=0.1):
    """Top: the reference and the image (same exposure, 4x the masked mean
    luminance to white, gamma 2.2); bottom left: img/ref - 1 in luminance,
    red positive, blue negative, full at +-scale, masked-out pixels grey."""
    Y, D = ref @ LUM, img @ LUM
    r = np.where(mask, D / np.maximum(Y, 1e-12) - 1, 0.0)
    e = np.zeros(r.shape + (3,))
    e[..., 0] = np.clip(r / scale, 0, 1)
    e[..., 2] = np.clip(-r / scale, 0, 1)
    e[~mask] = 0.3
    top = np.clip(np.concatenate([ref, img], 1) / (4 * Y[mask].mean()), 0, 1) ** (1 / 2.2)
    out = np.concatenate([top, np.concatenate([e, np.zeros_like(e)], 1)], 0)
    write_png(path, (np.repeat(np.repeat(out, 2, 0), 2, 1) * 255).astype(np.uint8))


def score_images(a):
    """Score images against a saved reference (image's .npy files)."""
    ref = np.load(a.ref)
    mask = np.load(a.mask)
    Yref = ref @ LUM
    dr, mi = init_mitsuba(a.variant)
    for path in a.images:
        b = load_image(mi, path)
        Y = b @ LUM
        raw, corr, pp = image_error(Y, Yref, mask, (a.ref_noise / 100) ** 2)
        bias = np.mean(Y[mask]) / np.mean(Yref[mask]) - 1
        print(f"| {os.path.basename(path)} | rel RMS {raw * 100:.3f} % | ref noise removed {corr * 100:.3f} % "
              f"| per pixel {pp * 100:.3f} % | mean Y {bias * 100:+.3f} % |")
        if a.figure:
            error_figure(a.figure, ref, b, mask)
            print(f"wrote {a.figure}", file=sys.stderr)


def image_compare(a):
    dr, mi = init_mitsuba(a.variant)
    W = H = a.size
    wd = tempfile.mkdtemp()
    scene, faces, cam = image_setup(a, dr, mi, wd, W, H)
    mask = interior_mask(dr, mi, scene, W, H)
    print(f"{W}x{H}, fov_y {cam['fov_y_degrees']}°: {mask.sum()} of {W * H} pixels away from edges", file=sys.stderr)
    t0 = time.process_time()
    w0 = time.time()
    half = a.ref_spp // 2
    h1 = render_many(dr, mi, scene, half, 1000, a.pass_spp)
    h2 = render_many(dr, mi, scene, half, 5000, a.pass_spp)
    ref = 0.5 * (h1 + h2)
    print(f"reference {a.ref_spp} spp: {time.process_time() - t0:.1f} CPU s, {time.time() - w0:.1f} wall s",
          file=sys.stderr)
    Yref = ref @ LUM
    dY = ((h1 - h2) @ LUM) / 2            # = (h1 - h2)/2: the noise of their mean
    ref_noise2 = np.mean(dY[mask] ** 2) / np.mean(Yref[mask] ** 2)
    ref_pp = math.sqrt(np.mean((dY[mask] / Yref[mask]) ** 2))
    print(f"reference noise over the mask (from its two halves): {math.sqrt(ref_noise2) * 100:.3f} % "
          f"(per-pixel relative RMS {ref_pp * 100:.3f} %)", file=sys.stderr)
    out_dir = a.out_dir
    os.makedirs(out_dir, exist_ok=True)
    # (numpy, not mi.Bitmap.write: with a one-thread pool the EXR writer hangs)
    np.save(os.path.join(out_dir, "mitsuba-cornell-%dspp.npy" % a.ref_spp), ref)
    np.save(os.path.join(out_dir, "mitsuba-cornell-mask.npy"), mask)
    rows = []
    render(dr, mi, scene, 1, 99)                       # warm the kernel cache
    for spp in a.spp:
        t0 = time.process_time()
        w0 = time.time()
        im = render_many(dr, mi, scene, spp, 20000 + 17 * spp, a.pass_spp)
        cpu = time.process_time() - t0
        wall = time.time() - w0
        raw, corr, pp = image_error(im @ LUM, Yref, mask, ref_noise2)
        rows.append(("Mitsuba path", f"{spp} spp", cpu, wall, raw, corr, pp))
        print(f"mitsuba {spp:5d} spp: {cpu:7.2f} CPU s {wall:7.2f} wall s  rel RMS {raw * 100:.3f} % "
              f"(ref noise removed {corr * 100:.3f} %, per pixel {pp * 100:.3f} %)", file=sys.stderr)
    for path in a.diffusor_hdr:
        b = load_image(mi, path)
        if b.shape[:2] != Yref.shape:
            raise SystemExit(f"{path}: {b.shape[1]}x{b.shape[0]} pixels, not {W}x{H}")
        Y = b @ LUM
        raw, corr, pp = image_error(Y, Yref, mask, ref_noise2)
        bias = np.mean(Y[mask]) / np.mean(Yref[mask]) - 1
        rows.append(("diffusor", os.path.basename(path), float("nan"), float("nan"), raw, corr, pp))
        print(f"{path}: rel RMS {raw * 100:.3f} % (ref noise removed {corr * 100:.3f} %, per pixel "
              f"{pp * 100:.3f} %), mean Y over the mask {bias * 100:+.3f} % vs Mitsuba", file=sys.stderr)
    print("\n| renderer | setting | CPU s | wall s | rel. RMS (Y) | ref. noise removed | per-pixel rel. RMS |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]:.2f} | {r[3]:.2f} | {r[4] * 100:.3f} % | {r[5] * 100:.3f} % "
              f"| {r[6] * 100:.3f} % |")


def rtrace_points(a):
    """RADIANCE rtrace -I at the points, with radiance_compare.py's scene
    conversion and pure Monte Carlo settings, written as a probe CSV."""
    sys.path.insert(0, os.path.join(ROOT, "benches"))
    import radiance_compare as rc
    points = rc.read_points(os.path.join(ROOT, a.points))
    with tempfile.TemporaryDirectory() as wd:
        octree = rc.make_octree("cornell", wd)
        vals, cpu, wall, cmd = rc.run_rtrace(octree, points, a.ad)
    print(f"{cmd}: {cpu:.1f} CPU s, {wall:.1f} wall s", file=sys.stderr)
    with open(a.out, "w") as f:
        f.write("x,y,z,nx,ny,nz,E_r,E_g,E_b,status,distance_m\n")
        for (p, n, _), v in zip(points, vals):
            f.write(",".join("%.6g" % c for c in list(p) + list(n) + list(v)) + ",ok,0\n")
    print(f"wrote {a.out}", file=sys.stderr)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--scene", default="scenes/cornell-box.ron")
    ap.add_argument("--points", default="docs/meshing-cornell-points.csv")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sp = sub.add_parser("points")
    sp.add_argument("--spp", type=int, default=524288)
    sp.add_argument("--batch", type=int, default=1024)
    sp.add_argument("--seed", type=int, default=1)
    sp.add_argument("--max-depth", type=int, default=-1)
    sp.add_argument("--rr-depth", type=int, default=5)
    sp.add_argument("--out", default="docs/mitsuba-cornell-reference.csv")
    sp.add_argument("--progress", action="store_true")
    sp.add_argument("--lift", type=float, default=LIFT_M, help="lift of the points along their normal, m")
    sc = sub.add_parser("compare")
    sc.add_argument("--mitsuba", default="docs/mitsuba-cornell-reference.csv")
    sc.add_argument("--reference", default="docs/meshing-cornell-reference.csv")
    sc.add_argument("--diffusor", nargs="*", default=[],
                    help="other probe-format CSVs to score against Mitsuba: diffusor's solution "
                         "(diffusor probe ... -o FILE), rtrace's (the rtrace command)")
    sc.add_argument("--per-face", action="store_true")
    si = sub.add_parser("image")
    si.add_argument("--size", type=int, default=128)
    si.add_argument("--ref-spp", type=int, default=4096)
    si.add_argument("--pass-spp", type=int, default=256)
    si.add_argument("--spp", type=lambda s: [int(v) for v in s.split(",")], default=[1, 4, 16, 64, 256, 1024])
    si.add_argument("--diffusor-image", "--diffusor-hdr", dest="diffusor_hdr", nargs="*", default=[],
                    help="diffusor render --width W --height W --hdr FILE.exr images to score too")
    sk = sub.add_parser("score")
    sk.add_argument("--ref", default="/tmp/mitsuba-cornell-4096spp.npy")
    sk.add_argument("--mask", default="/tmp/mitsuba-cornell-mask.npy")
    sk.add_argument("--ref-noise", type=float, default=0.0, help="the reference's noise, %% (image prints it)")
    sk.add_argument("--figure", help="PNG: reference, the (last) image, their relative error")
    sk.add_argument("images", nargs="+")
    si.add_argument("--out-dir", default="/tmp")
    sr = sub.add_parser("rtrace")
    sr.add_argument("--ad", type=int, default=2048)
    sr.add_argument("--out", default="/tmp/rtrace-cornell.csv")
    a = ap.parse_args()
    if a.cmd == "points":
        mitsuba_points(a)
    elif a.cmd == "compare":
        compare(a)
    elif a.cmd == "image":
        image_compare(a)
    elif a.cmd == "score":
        score_images(a)
    elif a.cmd == "rtrace":
        rtrace_points(a)


if __name__ == "__main__":
    main()
