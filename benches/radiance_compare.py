#!/usr/bin/env python3
"""diffusor against RADIANCE's rtrace: time to error at the same points, one thread each.

    python3 benches/radiance_compare.py                     # both scenes, full ladders
    python3 benches/radiance_compare.py --scene cornell --quick
    python3 benches/radiance_compare.py --scene room --write-points   # (re)make the room's points
    python3 benches/radiance_compare.py --check cornell     # rtrace at high settings vs the reference

Needs `pip install pyradiance matplotlib numpy` (pyradiance 1.3.1 bundles
RADIANCE 6.0a's rtrace and oconv) and a release build of diffusor
(`cargo build --release`; `--diffusor PATH` to use another binary).

For each scene: the scene's faces (RON Quad / Polygon objects, world
coordinates) are written as RADIANCE polygons with `plastic` (0 specularity,
0 roughness: Lambertian, reflectance = the RON's) or, for an emitter, an
`illum` of radiance Le whose alternate material is `plastic` of the emitter's
reflectance: shadow rays see the emission, every other ray sees a Lambertian
reflector, which is how diffusor's emitter behaves (L = Le + ρE/π). Then
- rtrace -I (irradiance at a point and normal, W/m² per channel, pure Monte
  Carlo: -aa 0, no irradiance cache) for -ad N over a geometric ladder;
- diffusor probe --threads 1 over a ladder of meshing settings;
each run's CPU time (user + sys of the child, one thread) and wall time are
recorded, the irradiance at every point is compared with diffusor's
independent Monte Carlo reference (`diffusor probe --reference`), and the
area-weighted relative RMS of luminance is written with the times to
docs/radiance-comparison.csv and charted in docs/radiance-comparison.png.
"""

import argparse
import csv
import json
import math
import os
import random
import re
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LUM = (0.2126, 0.7152, 0.0722)

# rtrace options, besides -ad. Pure Monte Carlo irradiance:
#  -I: irradiance at (origin, direction) = (point, normal)
#  -ab 16 ambient bounces; -aa 0 no irradiance cache (every ambient ray is
#  traced); -as 0 no extra super-samples; -lr 0 -lw 1e-6 Russian roulette
#  below weight 1e-6, no fixed reflection limit;
#  direct light: -dj 1 full jitter of the source samples (unbiased
#  penumbrae; the default -dj 0 puts a penumbra point's shadow rays at fixed
#  cell centres: +28 % at one Cornell floor point), -ds 0.02 source
#  subdivision (direct-only noise over the Cornell points: 9.1 % at the
#  default 0.2, 2.0 % at 0.05, 0.56 % at 0.02, for 0.04 s), -dt 0 -dc 1 every source shadow-tested,
#  -dr 0 no virtual sources (no mirrors), -dp 0 no pretest;
#  -u+ uncorrelated sampling; -n 1 one process.
RTRACE_OPTS = ["-h", "-I", "-ab", "16", "-aa", "0", "-as", "0", "-lr", "0", "-lw", "1e-6",
               "-dj", "1", "-ds", "0.02", "-dt", "0", "-dc", "1", "-dr", "0", "-dp", "0",
               "-u+", "-n", "1"]
# Points are lifted this far along their normal before rtrace (the probe
# points lie exactly on their surface).
LIFT_M = 1e-5

# The label of the row that runs the scene file's own settings. The bundled
# scenes' files ask for a coarse route of their own, so their other rows run
# `--solver-defaults` plus their flags: each row means what its flags say.
AS_SHIPPED = "scene file's route"

# The label of the row that runs the built-in defaults alone (what a bare
# model gets, at the default element size of diagonal / 30).
DEFAULTS = "built-in defaults"

# The solver and point reading the ladder's rows were first measured with
# (the built-in defaults until 2026-12-24): the solution read at the points,
# every shot with all of 64 cells to 0.1 % unshot, no hidden fill. The rows
# that name a gather replace the reading; "proj/fill" rows turn the fill on.
SOLUTION_READ = ["--interpolated", "--residual", "0.001", "--shooter-cells", "64",
                 "--full-cells-share", "0", "--fill-hidden=false"]


def solution_read(flags):
    """`flags` over SOLUTION_READ, each option given once (the CLI refuses
    a repeated one): an option `flags` names replaces SOLUTION_READ's, and
    a gather replaces the interpolated reading."""
    named = {f.split("=")[0] for f in flags if f.startswith("--")}
    if "--gather" in named:
        named.add("--interpolated")
    base, i = [], 0
    while i < len(SOLUTION_READ):
        f = SOLUTION_READ[i]
        takes_value = i + 1 < len(SOLUTION_READ) and not SOLUTION_READ[i + 1].startswith("--")
        if f.split("=")[0] not in named:
            base += SOLUTION_READ[i:i + 2] if takes_value else [f]
        i += 2 if takes_value else 1
    return base + flags


SCENES = {
    "cornell": {
        "ron": "scenes/cornell-box.ron",
        "solver_defaults": True,
        "points": "docs/meshing-cornell-points.csv",
        "reference": "docs/meshing-cornell-reference.csv",
        "rtrace_ad": [16, 32, 64, 128, 256, 512, 1024, 2048],
        "rtrace_ad_quick": [16, 64],
        "diffusor": [
            ("uniform h=0.1", solution_read(["--meshing", "uniform", "--element-size", "0.1"])),
            ("uniform h=0.05", solution_read(["--meshing", "uniform", "--element-size", "0.05"])),
            ("uniform h=0.025", solution_read(["--meshing", "uniform", "--element-size", "0.025"])),
            ("uniform h=0.0125", solution_read(["--meshing", "uniform", "--element-size", "0.0125"])),
            ("adaptive tol=0.1", solution_read(["--meshing", "adaptive", "--element-size", "0.025", "--mesh-tolerance", "0.1"])),
            ("adaptive tol=0.05 (the defaults until 2026-12-24)", solution_read(["--meshing", "adaptive", "--element-size", "0.025", "--mesh-tolerance", "0.05"])),
            ("adaptive tol=0.02", solution_read(["--meshing", "adaptive", "--element-size", "0.025", "--mesh-tolerance", "0.02"])),
            # A final gather at the points from a coarse solution: exact
            # direct light, the indirect read from the solution.
            ("uniform h=0.1 + gather 256", solution_read(["--meshing", "uniform", "--element-size", "0.1", "--gather", "256"])),
            ("uniform h=0.05 + gather 256", solution_read(["--meshing", "uniform", "--element-size", "0.05", "--gather", "256"])),
            ("uniform h=0.05 + gather 1024", solution_read(["--meshing", "uniform", "--element-size", "0.05", "--gather", "1024"])),
            ("uniform h=0.025 + gather 1024", solution_read(["--meshing", "uniform", "--element-size", "0.025", "--gather", "1024"])),
            # The same with the solution's indirect light made consistent
            # (projected source radiosity, hidden receivers filled) and a
            # coarser source: the gather makes the direct light exact.
            ("uniform h=0.05 + proj/fill, 32 cells + gather 1024", solution_read(["--meshing", "uniform", "--element-size", "0.05", "--source-radiosity", "projected",
              "--fill-hidden", "--shooter-cells", "32", "--gather", "1024"])),
            ("uniform h=0.025 + proj/fill, 32 cells + gather 4096", solution_read(["--meshing", "uniform", "--element-size", "0.025", "--source-radiosity", "projected",
              "--fill-hidden", "--shooter-cells", "32", "--gather", "4096"])),
            # The scene file's own settings (h = 0.035 + proj/fill, 32 cells,
            # residual 0.005, its points gathered with 1024 rays): `probe`
            # with no flags.
            (AS_SHIPPED, []),
            (DEFAULTS, []),
            (DEFAULTS + ", read at the vertices (what an export shows)", ["--interpolated"]),
        ],
        "diffusor_quick": [
            ("uniform h=0.1", solution_read(["--meshing", "uniform", "--element-size", "0.1"])),
            ("uniform h=0.05", solution_read(["--meshing", "uniform", "--element-size", "0.05"])),
        ],
    },
    "room": {
        "ron": "scenes/furnished-room.ron",
        "solver_defaults": True,
        "points": "docs/furnished-room-points.csv",
        "reference": "docs/furnished-room-reference.csv",
        "rtrace_ad": [16, 32, 64, 128, 256, 512],
        "rtrace_ad_quick": [16, 64],
        "diffusor": [
            ("uniform h=0.4", solution_read(["--meshing", "uniform", "--element-size", "0.4"])),
            ("uniform h=0.2", solution_read(["--meshing", "uniform", "--element-size", "0.2"])),
            ("uniform h=0.1", solution_read(["--meshing", "uniform", "--element-size", "0.1"])),
            ("adaptive tol=0.1", solution_read(["--meshing", "adaptive", "--element-size", "0.2", "--mesh-tolerance", "0.1"])),
            ("adaptive tol=0.05 (the defaults until 2026-12-24)", solution_read(["--meshing", "adaptive", "--element-size", "0.2", "--mesh-tolerance", "0.05"])),
            ("uniform h=0.4 + gather 256", solution_read(["--meshing", "uniform", "--element-size", "0.4", "--gather", "256"])),
            ("uniform h=0.2 + gather 256", solution_read(["--meshing", "uniform", "--element-size", "0.2", "--gather", "256"])),
            ("uniform h=0.2 + gather 1024", solution_read(["--meshing", "uniform", "--element-size", "0.2", "--gather", "1024"])),
            ("uniform h=0.1 + gather 1024", solution_read(["--meshing", "uniform", "--element-size", "0.1", "--gather", "1024"])),
            ("uniform h=0.2 + proj/fill, 32 cells + gather 1024", solution_read(["--meshing", "uniform", "--element-size", "0.2", "--source-radiosity", "projected",
              "--fill-hidden", "--shooter-cells", "32", "--gather", "1024"])),
            ("uniform h=0.1 + proj/fill, 32 cells + gather 4096", solution_read(["--meshing", "uniform", "--element-size", "0.1", "--source-radiosity", "projected",
              "--fill-hidden", "--shooter-cells", "32", "--gather", "4096"])),
            # The scene file's own settings (h = 0.2 + proj/fill, 32 cells,
            # residual 0.005, its points gathered with 1024 rays).
            (AS_SHIPPED, []),
            (DEFAULTS, []),
            (DEFAULTS + ", read at the vertices (what an export shows)", ["--interpolated"]),
        ],
        "diffusor_quick": [
            ("uniform h=0.4", solution_read(["--meshing", "uniform", "--element-size", "0.4"])),
            ("uniform h=0.2", solution_read(["--meshing", "uniform", "--element-size", "0.2"])),
        ],
    },
}


# ---------------------------------------------------------------- RADIANCE

def radiance_paths():
    import pyradiance
    base = os.path.dirname(pyradiance.__file__)
    env = dict(os.environ)
    env["RAYPATH"] = ".:" + os.path.join(base, "lib")
    return os.path.join(base, "bin"), env


def rtrace_version():
    bindir, env = radiance_paths()
    out = subprocess.run([os.path.join(bindir, "rtrace"), "-version"], env=env,
                         capture_output=True, text=True)
    return out.stdout.strip()


# ---------------------------------------------------------------- scene

def parse_ron(path):
    """Materials and faces (world-coordinate polygons) of a RON scene made of
    Quad / Polygon objects with an optional scale / translate transform."""
    text = open(path).read()
    text = re.sub(r"//[^\n]*", "", text)
    materials = {}
    for m in re.finditer(r'"([^"]+)"\s*:\s*\(\s*reflectance:\s*\(([^)]*)\)\s*(?:,\s*emission:\s*\(([^)]*)\))?',
                         text):
        rho = tuple(float(v) for v in m.group(2).split(","))
        le = tuple(float(v) for v in m.group(3).split(",")) if m.group(3) else (0.0, 0.0, 0.0)
        materials[m.group(1)] = (rho, le)
    faces = []
    obj_re = re.compile(r'\(\s*name:\s*"([^"]+)"(.*?)shape:\s*(Quad|Polygon)\(\[(.*?)\]\)\s*,?\s*\)', re.S)
    for m in obj_re.finditer(text):
        name, attrs, verts = m.group(1), m.group(2), m.group(4)
        mat = re.search(r'material:\s*"([^"]+)"', attrs).group(1)
        if "rotate" in attrs:
            raise SystemExit(f"{path}: object {name}: rotate is not supported by this converter")
        sm = re.search(r"scale:\s*([0-9.eE+-]+)", attrs)
        scale = float(sm.group(1)) if sm else 1.0
        tm = re.search(r"translate:\s*\(([^)]*)\)", attrs)
        tr = tuple(float(v) for v in tm.group(1).split(",")) if tm else (0.0, 0.0, 0.0)
        pts = [tuple(float(c) * scale + tr[i] for i, c in enumerate(v.split(",")))
               for v in re.findall(r"\(([^()]*)\)", verts)]
        faces.append((name, mat, pts))
    if "Box(" in text or "Obj(" in text:
        raise SystemExit(f"{path}: Box / Obj shapes are not supported by this converter")
    return materials, faces


def radiance_name(s):
    return re.sub(r"[^A-Za-z0-9_]", "_", s)


def planar(pts, tol=1e-9):
    """Whether a polygon's vertices lie in one plane (to tol × its size²)."""
    import numpy as np
    p = np.array(pts)
    n = np.cross(p[1] - p[0], p[2] - p[0])
    return all(abs(np.dot(n, q - p[0])) <= tol * np.dot(n, n) ** 0.75 for q in p[3:])


def write_rad(materials, faces, path):
    lines = ["# written by benches/radiance_compare.py"]
    for name, (rho, le) in materials.items():
        n = radiance_name(name)
        plastic = f"{rho[0]:.6g} {rho[1]:.6g} {rho[2]:.6g} 0 0"
        if any(le):
            lines.append(f"void plastic {n}_surface\n0\n0\n5 {plastic}\n")
            lines.append(f"void illum {n}\n1 {n}_surface\n0\n3 {le[0]:.6g} {le[1]:.6g} {le[2]:.6g}\n")
        else:
            lines.append(f"void plastic {n}\n0\n0\n5 {plastic}\n")
    for i, (name, mat, pts) in enumerate(faces):
        # A non-planar quad is two triangles (v0 v1 v2) (v0 v2 v3), as
        # diffusor's ray caster holds it (the Cornell box's red wall is 0.3 mm
        # off planar). Planar ones stay whole: RADIANCE samples a polygonal
        # source by cells of its bounding rectangle, and the light must be
        # one polygon for that to be exact.
        polys = [pts[:3], [pts[0], pts[2], pts[3]]] if len(pts) == 4 and not planar(pts) else [pts]
        for j, poly in enumerate(polys):
            coords = " ".join(f"{c:.9g}" for p in poly for c in p)
            lines.append(f"{radiance_name(mat)} polygon f{i}_{j}_{radiance_name(name)}\n0\n0\n{3 * len(poly)} {coords}\n")
    open(path, "w").write("\n".join(lines))


def make_octree(scene, workdir):
    materials, faces = parse_ron(os.path.join(ROOT, SCENES[scene]["ron"]))
    rad = os.path.join(workdir, scene + ".rad")
    write_rad(materials, faces, rad)
    bindir, env = radiance_paths()
    oct_path = os.path.join(workdir, scene + ".oct")
    with open(oct_path, "wb") as f:
        subprocess.run([os.path.join(bindir, "oconv"), rad], stdout=f, env=env, check=True)
    return oct_path


# ---------------------------------------------------------------- points, reference, error

def read_csv_rows(path):
    with open(path) as f:
        lines = [l for l in f if not l.startswith("#") and l.strip()]
    return list(csv.DictReader(lines))


def read_points(path):
    rows = read_csv_rows(path)
    return [(tuple(float(r[k]) for k in ("x", "y", "z")),
             tuple(float(r[k]) for k in ("nx", "ny", "nz")),
             float(r["area_m2"])) for r in rows]


def read_irradiance(path):
    """E (and se if present) per row; None where status is not ok."""
    out = []
    for r in read_csv_rows(path):
        if r.get("status", "ok") != "ok" or r["E_r"] == "":
            out.append(None)
            continue
        e = tuple(float(r[k]) for k in ("E_r", "E_g", "E_b"))
        se = tuple(float(r[k]) for k in ("se_r", "se_g", "se_b")) if "se_r" in r else None
        out.append((e, se))
    return out


def lum(c):
    return sum(k * v for k, v in zip(LUM, c))


def error(values, reference, points):
    """Area-weighted relative RMS of luminance irradiance, the reference's noise
    subtracted (as docs/meshing.md does per channel):
        raw² = Σ w (Y − Ŷ)² / Σ w Ŷ²,  corrected² = max(0, Σ w (Y − Ŷ)² − N) / (Σ w Ŷ² − N),
    N = Σ w σ_Y², σ_Y = Σ_c k_c σ_c (the channels of one path are correlated; this
    is the upper bound). A point diffusor did not read (status not ok) is
    counted with Y = 0 so that it cannot hide an error; `missing` counts them.
    Also the per-channel measure of docs/meshing.md (corrected)."""
    num = den = var = 0.0
    cnum = cden = cvar = 0.0
    missing = 0
    for v, r, p in zip(values, reference, points):
        if r is None:
            continue
        w = p[2]
        (re_, se) = r
        if v is None:
            missing += 1
            v = (0.0, 0.0, 0.0)
        yr, yv = lum(re_), lum(v)
        sy = sum(k * s for k, s in zip(LUM, se)) if se else 0.0
        num += w * (yv - yr) ** 2
        den += w * yr * yr
        var += w * sy * sy
        cnum += w * sum((a - b) ** 2 for a, b in zip(v, re_))
        cden += w * sum(b * b for b in re_)
        cvar += w * sum(s * s for s in se) if se else 0.0
    return {
        "rel_rms": math.sqrt(max(0.0, num - var) / (den - var)),
        "rel_rms_raw": math.sqrt(num / den),
        "ref_noise": math.sqrt(var / den),
        "rel_rms_channels": math.sqrt(max(0.0, cnum - cvar) / (cden - cvar)),
        "missing": missing,
    }


# ---------------------------------------------------------------- runs

def timed(cmd, stdin_data=None, env=None):
    """Run cmd; (stdout bytes, cpu seconds of the child, wall seconds)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, input=stdin_data, capture_output=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stderr.decode()[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return out.stdout, cpu, wall


def run_rtrace(octree, points, ad, extra=(), seed_opts=()):
    bindir, env = radiance_paths()
    lines = []
    for (p, n, _) in points:
        q = [p[i] + LIFT_M * n[i] for i in range(3)]
        lines.append(f"{q[0]:.9g} {q[1]:.9g} {q[2]:.9g} {n[0]:.9g} {n[1]:.9g} {n[2]:.9g}")
    data = ("\n".join(lines) + "\n").encode()
    opts = RTRACE_OPTS + ["-ad", str(ad)] + list(extra)
    cmd = [os.path.join(bindir, "rtrace")] + opts + [octree]
    out, cpu, wall = timed(cmd, data, env)
    vals = []
    for line in out.decode().split("\n"):
        if line.strip():
            vals.append(tuple(float(v) for v in line.split()[:3]))
    if len(vals) != len(points):
        raise SystemExit(f"rtrace returned {len(vals)} values for {len(points)} points")
    return vals, cpu, wall, "rtrace " + " ".join(opts)


def run_diffusor(exe, scene, label, args, workdir):
    out_csv = os.path.join(workdir, "probe.csv")
    report = os.path.join(workdir, "probe.json")
    sc = SCENES[scene]
    if sc.get("solver_defaults") and label != AS_SHIPPED:
        args = ["--solver-defaults"] + args
    cmd = [exe, "probe", os.path.join(ROOT, sc["ron"]), "--points", os.path.join(ROOT, sc["points"]),
           "-o", out_csv, "--threads", "1", "-q", "--report", report] + args
    _, cpu, wall = timed(cmd)
    vals = [None if r is None else r[0] for r in read_irradiance(out_csv)]
    rep = json.load(open(report))
    return vals, cpu, wall, rep, "diffusor probe " + " ".join([sc["ron"], "--points", sc["points"], "--threads", "1"] + args)


# ---------------------------------------------------------------- equal-error ratio

def interp_time(curve, err):
    """log–log interpolation of seconds at error `err` on a curve of (seconds, error)
    (its lower envelope: points sorted by time, the running minimum of error).
    None outside its range."""
    pts = sorted(curve)
    env = []
    for t, e in pts:
        if not env or e < env[-1][1]:
            env.append((t, e))
    for (t0, e0), (t1, e1) in zip(env, env[1:]):
        if e1 <= err <= e0:
            if e0 == e1:
                return t0
            f = (math.log(err) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
    return None


# ---------------------------------------------------------------- main

def compare(scene, quick, exe, rows, workdir):
    sc = SCENES[scene]
    points = read_points(os.path.join(ROOT, sc["points"]))
    reference = read_irradiance(os.path.join(ROOT, sc["reference"]))
    assert len(points) == len(reference), (len(points), len(reference))
    octree = make_octree(scene, workdir)
    for ad in sc["rtrace_ad_quick" if quick else "rtrace_ad"]:
        vals, cpu, wall, cmd = run_rtrace(octree, points, ad)
        e = error(vals, reference, points)
        rows.append(dict(scene=scene, tool="rtrace", settings=f"-ad {ad}", cpu_s=cpu, wall_s=wall,
                         report_s="", elements="", command=cmd, **e))
        print(f"{scene} rtrace -ad {ad}: {cpu:.2f} s cpu, {wall:.2f} s wall, "
              f"rel RMS {100 * e['rel_rms']:.3f} % (raw {100 * e['rel_rms_raw']:.3f} %, "
              f"ref noise {100 * e['ref_noise']:.3f} %)", flush=True)
    for label, args in sc["diffusor_quick" if quick else "diffusor"]:
        vals, cpu, wall, rep, cmd = run_diffusor(exe, scene, label, args, workdir)
        e = error(vals, reference, points)
        rep_s = sum(v for v in rep.get("seconds", {}).values() if isinstance(v, (int, float)))
        rows.append(dict(scene=scene, tool="diffusor", settings=label, cpu_s=cpu, wall_s=wall,
                         report_s=rep_s, elements=rep.get("elements", ""), command=cmd, **e))
        print(f"{scene} diffusor {label}: {cpu:.2f} s cpu, {wall:.2f} s wall ({rep_s:.2f} s in report), "
              f"{rep.get('elements')} elements, rel RMS {100 * e['rel_rms']:.3f} % "
              f"(missing {e['missing']})", flush=True)


def ratios(rows, scene, levels=(0.005, 0.01, 0.02, 0.04)):
    rt = [(r["cpu_s"], r["rel_rms"]) for r in rows if r["scene"] == scene and r["tool"] == "rtrace"]
    df = [(r["cpu_s"], r["rel_rms"]) for r in rows if r["scene"] == scene and r["tool"] == "diffusor"]
    out = []
    for lv in levels:
        a, b = interp_time(rt, lv), interp_time(df, lv)
        out.append((lv, a, b, (a / b) if a and b else None))
    return out


def chart(rows, scenes, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(scenes), figsize=(6.5 * len(scenes), 5), squeeze=False)
    for ax, scene in zip(axes[0], scenes):
        rt = sorted((r["cpu_s"], r["rel_rms"], r["settings"]) for r in rows
                    if r["scene"] == scene and r["tool"] == "rtrace")
        ax.plot([t for t, _, _ in rt], [100 * e for _, e, _ in rt], "o-", color="tab:red",
                label="RADIANCE rtrace -I, -aa 0 (ladder of -ad)")
        for t, e, s in rt:
            ax.annotate(s.replace("-ad ", ""), (t, 100 * e), fontsize=7, xytext=(3, 3),
                        textcoords="offset points", color="tab:red")
        for kind, color, marker in (("uniform", "tab:blue", "s"), ("adaptive", "tab:green", "^")):
            df = sorted((r["cpu_s"], r["rel_rms"], r["settings"]) for r in rows
                        if r["scene"] == scene and r["tool"] == "diffusor" and r["settings"].startswith(kind))
            if not df:
                continue
            ax.plot([t for t, _, _ in df], [100 * e for _, e, _ in df], marker + "-", color=color,
                    label=f"diffusor probe, {kind}")
            for t, e, s in df:
                ax.annotate(s.split(" ", 1)[1], (t, 100 * e), fontsize=7, xytext=(3, -9),
                            textcoords="offset points", color=color)
        shipped = [(r["cpu_s"], r["rel_rms"]) for r in rows
                   if r["scene"] == scene and r["tool"] == "diffusor" and r["settings"] == AS_SHIPPED]
        if shipped:
            ax.plot([t for t, _ in shipped], [100 * e for _, e in shipped], "*", ms=14,
                    color="tab:purple", label="diffusor probe, the scene file's own settings")
        for label, style, name in ((DEFAULTS, "D", "diffusor probe, the built-in defaults (a bare model)"),
                                   (DEFAULTS + ", read at the vertices (what an export shows)", "d",
                                    "the same, read at the vertices (what an export shows)")):
            pts = [(r["cpu_s"], r["rel_rms"]) for r in rows
                   if r["scene"] == scene and r["tool"] == "diffusor" and r["settings"] == label]
            if pts:
                ax.plot([t for t, _ in pts], [100 * e for _, e in pts], style, ms=9,
                        color="black", label=name)
        noise = max(r["ref_noise"] for r in rows if r["scene"] == scene)
        ax.axhline(100 * noise, color="grey", lw=0.8, ls=":", label=f"reference noise {100 * noise:.3f} %")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU seconds, one thread")
        ax.set_ylabel("area-weighted relative RMS of luminance irradiance, %")
        ax.set_title({"cornell": "Cornell box (573 points)", "room": "Furnished room"}.get(scene, scene))
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", choices=["cornell", "room", "both"], default="both")
    ap.add_argument("--quick", action="store_true", help="two runs of each tool; writes under /tmp")
    ap.add_argument("--diffusor", default=os.path.join(ROOT, "target", "release", "diffusor"))
    ap.add_argument("--check", choices=["cornell", "room"],
                    help="rtrace at high settings against the reference, per point, then exit")
    ap.add_argument("--check-ad", type=int, default=4096)
    ap.add_argument("--write-points", action="store_true",
                    help="write the room's scene and stratified points (benches/furnished_room.py)")
    ap.add_argument("--out", default=None, help="CSV path (default docs/radiance-comparison.csv)")
    ap.add_argument("--replot", nargs="+", metavar="CSV",
                    help="no runs: merge these result CSVs into --out (default docs/radiance-comparison.csv), "
                         "print the equal-error ratios and draw the chart")
    a = ap.parse_args()
    workdir = tempfile.mkdtemp(prefix="radiance-compare-")

    if a.write_points:
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import furnished_room
        furnished_room.write_all(ROOT)
        return

    if a.check:
        sc = SCENES[a.check]
        points = read_points(os.path.join(ROOT, sc["points"]))
        reference = read_irradiance(os.path.join(ROOT, sc["reference"]))
        octree = make_octree(a.check, workdir)
        vals, cpu, wall, cmd = run_rtrace(octree, points, a.check_ad)
        e = error(vals, reference, points)
        print(f"{cmd}: {cpu:.1f} s cpu; rel RMS vs reference {100 * e['rel_rms']:.3f} % "
              f"(raw {100 * e['rel_rms_raw']:.3f} %, reference noise {100 * e['ref_noise']:.3f} %)")
        # Mean signed difference (a bias would show here, noise averages out).
        sw = sum(p[2] * lum(r[0]) for p, r in zip(points, reference) if r)
        dw = sum(p[2] * (lum(v) - lum(r[0])) for p, v, r in zip(points, vals, reference) if r)
        print(f"area-weighted mean luminance difference (rtrace − reference) / mean: {100 * dw / sw:+.3f} %")
        return

    scenes = ["cornell", "room"] if a.scene == "both" else [a.scene]
    if a.replot:
        rows = []
        for path in a.replot:
            for r in read_csv_rows(path):
                for k in ("cpu_s", "wall_s", "rel_rms", "rel_rms_raw", "ref_noise", "rel_rms_channels"):
                    r[k] = float(r[k])
                rows.append(r)
        scenes = [s for s in ("cornell", "room") if any(r["scene"] == s for r in rows)]
        finish(rows, scenes, a.out or os.path.join(ROOT, "docs", "radiance-comparison.csv"), a,
               "# merged by python3 benches/radiance_compare.py --replot " + " ".join(a.replot) + "\n")
        return
    if not os.path.exists(a.diffusor):
        raise SystemExit(f"no diffusor binary at {a.diffusor}: cargo build --release")
    rows = []
    for scene in scenes:
        compare(scene, a.quick, a.diffusor, rows, workdir)
    base = a.out or (os.path.join(tempfile.gettempdir(), "radiance-comparison-quick.csv") if a.quick
                     else os.path.join(ROOT, "docs", "radiance-comparison.csv"))
    finish(rows, scenes, base, a, "# written by python3 benches/radiance_compare.py"
           + (" --quick" if a.quick else "") + (f" --scene {a.scene}" if a.scene != "both" else "") + "\n")


def finish(rows, scenes, base, a, how):
    fields = ["scene", "tool", "settings", "cpu_s", "wall_s", "report_s", "elements", "rel_rms",
              "rel_rms_raw", "ref_noise", "rel_rms_channels", "missing", "command"]
    with open(base, "w", newline="") as f:
        ver = subprocess.run([a.diffusor, '--version'], capture_output=True, text=True).stdout.strip() \
            if os.path.exists(a.diffusor) else "?"
        f.write(f"# {rtrace_version()}; {ver}; times: CPU seconds (user + sys) of the one-thread child\n")
        f.write(how)
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{r[k]:.6g}" if isinstance(r[k], float) else r.get(k, "")) for k in fields})
    print(f"wrote {base}")
    for scene in scenes:
        print(f"{scene}: CPU seconds at equal error (rtrace / diffusor = ratio; > 1: diffusor faster)")
        for lv, t_rt, t_df, ratio in ratios(rows, scene):
            f = lambda x: "—" if x is None else f"{x:.3g}"
            print(f"  {100 * lv:.1f} %: rtrace {f(t_rt)} s, diffusor {f(t_df)} s, ratio {f(ratio)}")
    png = base[:-4] + ".png"
    chart(rows, scenes, png)
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
