#!/usr/bin/env python3
"""Whole-image error against single-thread time, log-log, one panel per scene,
from docs/image-comparison.csv (docs/mitsuba-comparison.md, "Direct light per
pixel", has the commands behind every row).

    python3 benches/image_chart.py docs/image-comparison.csv docs/image-comparison.png

Mitsuba's points are joined by the 1/sqrt(t) line through its longest run (a
path tracer's error falls so); the ratio printed for each diffusor row is
Mitsuba's time on that line at the row's error over the row's time."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    src, out = sys.argv[1], sys.argv[2]
    with open(src) as f:
        rows = list(csv.DictReader(l for l in f if not l.startswith("#")))
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(1, len(scenes), figsize=(6 * len(scenes), 4.8), squeeze=False)
    for ax, scene in zip(axes[0], scenes):
        mine = [r for r in rows if r["scene"] == scene]
        mi = sorted((float(r["cpu_s"]), float(r["error_pct"])) for r in mine if r["renderer"] == "mitsuba")
        t_ref, e_ref = mi[-1]
        ts = [t for t, _ in mi]
        ax.plot(ts, [e for _, e in mi], "o", color="black", label="Mitsuba 3 path tracer")
        lo, hi = min(ts) / 2, max(ts) * 8
        ax.plot([lo, hi], [e_ref * (t_ref / lo) ** 0.5, e_ref * (t_ref / hi) ** 0.5], "-", color="grey", lw=0.8,
                label="Mitsuba, 1/√t")
        for r in mine:
            if r["renderer"] != "diffusor":
                continue
            t, e = float(r["cpu_s"]), float(r["error_pct"])
            ratio = t_ref * (e_ref / e) ** 2 / t
            direct = "--pixel-direct" in r["flags"]
            ax.plot(t, e, "s" if direct else "^", color="tab:blue" if direct else "tab:orange")
            ax.annotate(f"{r['setting']} ({ratio:.0f}×)", (t, e), fontsize=7, xytext=(4, 2),
                        textcoords="offset points")
            print(f"{scene}: {r['setting']}: {e:.3f} % in {t:.2f} s; Mitsuba at that error {t_ref * (e_ref / e) ** 2:.1f} s: {ratio:.1f}×")
        ax.plot([], [], "s", color="tab:blue", label="diffusor --pixel-direct")
        ax.plot([], [], "^", color="tab:orange", label="diffusor, rasterized solution")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU seconds, one thread (whole process)")
        ax.set_ylabel("relative RMS luminance error, % (reference noise removed)")
        ax.set_title(f"{scene}, 128 × 128 view")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
