#!/usr/bin/env python3
"""Ray throughput of diffusor's caster against Embree (PyPI `embreex`), same
triangles, same rays, same machine, in one run, single thread each.

    python3 benches/embree_compare.py [cornell|room ...] [--rays N] [--repeats K]

For each scene it exports the BVH's triangles and three ray sets with
`cargo run --release --example rays -- export` (see examples/rays.rs for the
file layout), then alternates K times: diffusor timing (`rays -- time`, which
reports the median of 3 passes) and Embree timing (median of 3 passes of
`EmbreeScene.run`), and prints the medians and the ratio diffusor / Embree
(> 1: diffusor is faster).

embreex's `run` loops over the rays in Cython, calling rtcIntersect1 /
rtcOccluded1 once per ray on one thread; t_near is 0 and t_far the ray's t_max.
Embree cannot ignore the two end patches the way diffusor's occlusion query
does; the solver's shadow rays start 1e-6·diagonal above the receiver and stop
1e-5·length short of the source, so with t_near = 0 Embree's answers agree
with diffusor's (the hit counts are printed to check).
"""
import argparse
import json
import statistics
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh

ROOT = Path(__file__).resolve().parent.parent


def read(path):
    data = path.read_bytes()
    assert data[:8] == b"DFRAYS01", "not a diffusor ray file"
    at = 8
    (ntri,) = struct.unpack_from("<I", data, at)
    at += 4
    tris = np.frombuffer(data, dtype="<f4", count=ntri * 9, offset=at).reshape(ntri, 3, 3)
    at += ntri * 36
    (nsets,) = struct.unpack_from("<I", data, at)
    at += 4
    sets = []
    for _ in range(nsets):
        (n,) = struct.unpack_from("<I", data, at)
        at += 4
        name = data[at : at + n].decode()
        at += n
        kind = data[at]
        at += 1
        (nr,) = struct.unpack_from("<I", data, at)
        at += 4
        rec = np.frombuffer(
            data, dtype=np.dtype([("f", "<f4", 7), ("ignore", "<u4", 2)]), count=nr, offset=at
        )
        at += nr * 36
        f = rec["f"]
        sets.append(
            dict(
                name=name,
                occluded=kind == 1,
                origins=np.ascontiguousarray(f[:, 0:3], dtype=np.float32),
                directions=np.ascontiguousarray(f[:, 3:6], dtype=np.float32),
                tmax=np.ascontiguousarray(np.minimum(f[:, 6], 1e37), dtype=np.float32),
            )
        )
    return np.ascontiguousarray(tris, dtype=np.float32), sets


def embree_pass(scene, s):
    t = time.perf_counter()
    res = scene.run(s["origins"], s["directions"], dists=s["tmax"],
                    query="OCCLUDED" if s["occluded"] else "INTERSECT")
    dt = time.perf_counter() - t
    # INTERSECT: primID or -1; OCCLUDED: embreex gives -1 for unoccluded rays.
    hits = int(np.count_nonzero(np.asarray(res) != -1))
    return dt, hits


def cargo(*args):
    out = subprocess.run(
        ["cargo", "run", "--release", "--quiet", "--example", "rays", "--", *args],
        cwd=ROOT, check=True, capture_output=True, text=True,
    )
    return out.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenes", nargs="*", default=["cornell", "room"])
    ap.add_argument("--rays", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--dir", default=str(ROOT / "target" / "rays"))
    a = ap.parse_args()
    Path(a.dir).mkdir(parents=True, exist_ok=True)
    print("| scene | rays | diffusor Mrays/s | Embree (embreex) Mrays/s | ratio | hits diffusor / Embree |")
    print("|---|---|---:|---:|---:|---|")
    for name in a.scenes:
        path = Path(a.dir) / f"{name}.rays"
        cargo("export", name, str(path), str(a.rays))
        tris, sets = read(path)
        scene = rtcs.EmbreeScene()
        TriangleMesh(scene, tris)
        embree_pass(scene, sets[0])  # commits the scene (builds the BVH)
        ours = {s["name"]: [] for s in sets}
        theirs = {s["name"]: [] for s in sets}
        our_hits, their_hits = {}, {}
        for _ in range(a.repeats):
            for r in json.loads(cargo("time", name, str(path), "3")):
                ours[r["name"]].append(r["rays_per_second"])
                our_hits[r["name"]] = r["hits"]
            for s in sets:
                passes = [embree_pass(scene, s) for _ in range(3)]
                dt = statistics.median(p[0] for p in passes)
                theirs[s["name"]].append(len(s["origins"]) / dt)
                their_hits[s["name"]] = passes[0][1]
        for s in sets:
            n = s["name"]
            d, e = statistics.median(ours[n]), statistics.median(theirs[n])
            print(f"| {name} ({len(tris)} tris) | {n} | {d / 1e6:.2f} | {e / 1e6:.2f} | "
                  f"{d / e:.2f} | {our_hits[n]} / {their_hits[n]} of {len(s['origins'])} |")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
