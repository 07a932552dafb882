"""Fixtures of the Python module's tests: the tool to compare against (AUTOTOUR_BINARY), the
sample scan copied into a temporary directory (its LOD cache is written there, not in the repo),
and decoders for the tool's PNG and PFM outputs (no PIL on a plain Debian)."""

import json
import os
import shutil
import struct
import subprocess
import zlib

import numpy as np
import pytest

SOURCE_DIR = os.environ.get("AUTOTOUR_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))


@pytest.fixture(scope="session")
def binary():
    path = os.environ.get("AUTOTOUR_BINARY")
    if not path or not os.access(path, os.X_OK):
        pytest.fail("AUTOTOUR_BINARY must name the autotour tool (ctest sets it)")
    return path


@pytest.fixture(scope="session")
def room(tmp_path_factory):
    """An absolute path to a copy of data/sample/room.ply (resumable tours need an absolute path)."""
    d = tmp_path_factory.mktemp("scan")
    path = d / "room.ply"
    shutil.copy(os.path.join(SOURCE_DIR, "data", "sample", "room.ply"), path)
    return str(path)


@pytest.fixture(scope="session")
def scan(room):
    import autotour
    autotour.set_log_level("warn")
    return autotour.read_scan(room)


def run_cli(binary, *args, check=True):
    """Runs the tool quietly; returns (returncode, stdout, stderr)."""
    p = subprocess.run([binary, "-q", *map(str, args)], capture_output=True, text=True, stdin=subprocess.DEVNULL)
    if check and p.returncode != 0:
        raise AssertionError(f"autotour {' '.join(map(str, args))} failed ({p.returncode}): {p.stderr}")
    return p.returncode, p.stdout, p.stderr


def cli_json(binary, *args):
    return json.loads(run_cli(binary, *args)[1])


def read_png(path):
    """Decodes an 8-bit non-interlaced greyscale/RGB/RGBA PNG (what io::WritePng writes) into an
    H x W x C uint8 array, undoing the five scanline filters (PNG spec, section 9)."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
    width, height, depth, colour, _, _, interlace = header
    assert depth == 8 and interlace == 0, "only 8-bit non-interlaced PNGs"
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[colour]
    raw = zlib.decompress(idat)
    stride = width * channels
    out = np.zeros((height, stride), dtype=np.int32)
    prev = np.zeros(stride, dtype=np.int32)
    for y in range(height):
        line = raw[y * (stride + 1):(y + 1) * (stride + 1)]
        f, cur = line[0], np.frombuffer(line[1:], dtype=np.uint8).astype(np.int32)
        if f == 0:
            row = cur
        elif f == 2:
            row = (cur + prev) & 0xFF
        else:  # 1 (sub), 3 (average), 4 (Paeth) need the reconstructed left neighbour
            row = np.zeros(stride, dtype=np.int32)
            for x in range(stride):
                a = row[x - channels] if x >= channels else 0
                b = prev[x]
                c = prev[x - channels] if x >= channels else 0
                if f == 1:
                    pred = a
                elif f == 3:
                    pred = (a + b) // 2
                elif f == 4:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                else:
                    raise AssertionError(f"bad PNG filter {f}")
                row[x] = (cur[x] + pred) & 0xFF
        out[y] = row
        prev = row
    return out.astype(np.uint8).reshape(height, width, channels)


def read_pfm(path):
    """A little-endian grey PFM (io::WritePfm: rows bottom to top) as an H x W float32 array."""
    with open(path, "rb") as f:
        assert f.readline().strip() == b"Pf"
        width, height = map(int, f.readline().split())
        assert float(f.readline()) < 0, "big-endian PFM"
        values = np.frombuffer(f.read(), dtype="<f4")
    return values.reshape(height, width)[::-1]
