#!/usr/bin/env python3
"""autotour from Python: read a scan, render one view, run a tour with a progress callback, plot
its entropy (docs/python.md).

    PYTHONPATH=build/python /usr/bin/python3 examples/python/example.py data/sample/room.ply out [STEPS]

writes out/view.png (the view from the middle of the scan's box), out/depth.npy, the tour into
out/tour and, when matplotlib is importable, out/entropy.png; prints one line per 25 steps and a
last line "done: <steps> steps, termination <why>".
"""

import os
import struct
import sys
import zlib

import numpy as np

import autotour


def write_png(path, rgb):
    """An H x W x 3 uint8 array as an RGB PNG, with the standard library only (zlib)."""
    height, width, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(height))  # filter 0 (none) per row

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8-bit RGB, not interlaced
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 6)) +
                chunk(b"IEND", b""))


def main():
    if len(sys.argv) < 3:
        sys.exit(f"usage: {sys.argv[0]} SCAN OUT_DIR [STEPS]")
    scan_path, out = sys.argv[1], sys.argv[2]
    steps = int(sys.argv[3]) if len(sys.argv) > 3 else 100
    os.makedirs(out, exist_ok=True)
    autotour.set_log_level("warn")

    # 1. Read the scan (through its LOD octree, cached beside it) and describe it.
    scan = autotour.read_scan(scan_path)
    info = scan.info()
    print(f"scan: {info['points']} points, format {info['format']}, spacing {info['spacing']:.4g}")

    # 2. One view from the middle of the scan's box, looking along +x, slightly down.
    centre = (np.array(info["bbox_min"]) + np.array(info["bbox_max"])) / 2
    pose = (*centre, 0.0, -10.0)  # x, y, z, pan_deg, tilt_deg
    rgb, depth = scan.render(pose)
    write_png(os.path.join(out, "view.png"), rgb)
    np.save(os.path.join(out, "depth.npy"), depth)
    probe = scan.probe(pose)
    print(f"view: entropy {probe['entropy']:.3f} bits, coverage {100 * probe['coverage']:.0f} %")

    # 3. A tour from the automatic start, with a progress callback.
    def progress(record):
        if (record["step"] + 1) % 25 == 0:
            print(f"step {record['step'] + 1}: phase {record['phase']}, entropy {record['entropy']:.3f} bits, "
                  f"flow {record['flow_mean']:.2f} px", flush=True)
        return True  # False would stop the tour here

    tour = scan.explore(steps=steps, out=os.path.join(out, "tour"), force=True, callback=progress)
    print(f"done: {tour.steps} steps, termination {tour.termination}")

    # 4. The entropy along the tour.
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("plot: matplotlib is not importable (Debian: python3-matplotlib); no entropy.png")
        return
    m = tour.metrics
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot(m["step"], m["entropy"])
    ax.set_xlabel("step")
    ax.set_ylabel("entropy (bits)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "entropy.png"))
    print(f"plot: {os.path.join(out, 'entropy.png')}")


if __name__ == "__main__":
    main()
