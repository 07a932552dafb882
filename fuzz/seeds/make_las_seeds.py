#!/usr/bin/env python3
"""Writes the LAS fuzz seeds in fuzz/seeds/las/: three points each, in the point formats the reader
handles (LAS 1.2 PDRF 0-3, LAS 1.4 PDRF 6-8), one with a VLR and extra bytes. Our own files, so
they may live in the repository (PDAL's test files are read in place from ../shared, never copied).
io/las_reader_test.cc checks that every seed reads back as these three points.

Usage: fuzz/seeds/make_las_seeds.py   (rewrites the seeds; they are committed)
"""
import os
import struct

MIN_RECORD = {0: 20, 1: 28, 2: 26, 3: 34, 6: 30, 7: 36, 8: 38}
RGB_OFFSET = {0: -1, 1: -1, 2: 20, 3: 28, 6: -1, 7: 30, 8: 30}
XYZ = [(100, -200, 300), (-123456, 654321, 7), (0, 1, -2)]
RGB = [(10 * 257, 20 * 257, 30 * 257), (65535, 0, 128 * 257), (257, 2 * 257, 3 * 257)]
INTENSITY = [100, 900, 500]
SCALE = (0.01, 0.01, 0.01)
OFFSET = (1000.0, 2000.0, 10.0)


def build(minor, pdrf, vlr=b"", extra=0):
    header_size = 375 if minor >= 4 else 227
    vlrs = b""
    if vlr:
        h = bytearray(54)
        h[2:15] = b"autotour_seed"
        struct.pack_into("<HH", h, 18, 1, len(vlr))
        vlrs = bytes(h) + vlr
    offset = header_size + len(vlrs)
    stride = MIN_RECORD[pdrf] + extra
    h = bytearray(header_size)
    h[0:4] = b"LASF"
    h[24], h[25] = 1, minor
    h[26:39] = b"autotour seed"
    struct.pack_into("<HIIBHI", h, 94, header_size, offset, 1 if vlr else 0, pdrf, stride,
                     0 if pdrf >= 6 else len(XYZ))
    for a in range(3):
        vals = [p[a] * SCALE[a] + OFFSET[a] for p in XYZ]
        struct.pack_into("<d", h, 131 + 8 * a, SCALE[a])
        struct.pack_into("<d", h, 155 + 8 * a, OFFSET[a])
        struct.pack_into("<dd", h, 179 + 16 * a, max(vals), min(vals))
    if minor >= 4:
        struct.pack_into("<QIQ", h, 235, 0, 0, len(XYZ))
    out = bytes(h) + vlrs
    for i, p in enumerate(XYZ):
        rec = bytearray(stride)
        struct.pack_into("<iiiH", rec, 0, *p, INTENSITY[i])
        if RGB_OFFSET[pdrf] >= 0:
            struct.pack_into("<HHH", rec, RGB_OFFSET[pdrf], *RGB[i])
        for k in range(MIN_RECORD[pdrf], stride):
            rec[k] = 0xEE
        out += bytes(rec)
    return out


def main():
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "las")
    os.makedirs(here, exist_ok=True)
    seeds = {f"las12_pdrf{p}.las": build(2, p) for p in (0, 1, 2, 3)}
    seeds.update({f"las14_pdrf{p}.las": build(4, p) for p in (6, 7, 8)})
    seeds["las12_pdrf2_vlr_extra.las"] = build(2, 2, vlr=b"seed vlr payload", extra=4)
    for name, data in seeds.items():
        with open(os.path.join(here, name), "wb") as f:
            f.write(data)


if __name__ == "__main__":
    main()
