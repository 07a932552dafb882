"""Scans from files and from NumPy arrays: info() equals `autotour info --json`, arrays are stored
as a file's points are, and bad input raises the CLI's one-line error."""

import os

import numpy as np
import pytest

import autotour
from conftest import SOURCE_DIR, cli_json, run_cli

# What differs between two opens of the same scan: wall times, and whether the cache was built
# or loaded.
TIMES = {"load_seconds", "read_seconds", "spacing_seconds"}
LOD_TIMES = {"build_seconds", "open_seconds", "cache_status"}


def without_times(info):
    out = {k: v for k, v in info.items() if k not in TIMES}
    if out.get("lod") is not None:
        out["lod"] = {k: v for k, v in out["lod"].items() if k not in LOD_TIMES}
    return out


def test_version_is_the_tools(binary):
    _, out, _ = run_cli(binary, "--version")
    assert out.strip() == "autotour " + autotour.__version__


def test_info_equals_cli(binary, room, scan):
    cli = cli_json(binary, "info", room, "--json", "--no-suggest")
    py = scan.info()
    assert set(py) == set(cli)
    assert without_times(py) == without_times(cli)
    assert len(scan) == cli["points"]


def test_info_no_lod_equals_cli(binary, room):
    cli = cli_json(binary, "info", room, "--json", "--no-lod", "--no-suggest")
    py = autotour.read_scan(room, no_lod=True).info()
    assert py["lod"] is None
    assert without_times(py) == without_times(cli)


def test_missing_file_is_the_clis_error(binary, tmp_path):
    missing = str(tmp_path / "nothing.ply")
    code, _, err = run_cli(binary, "info", missing, check=False)
    assert code == 2
    with pytest.raises(autotour.InputError) as e:
        autotour.read_scan(missing)
    assert err.strip() == "autotour: error: " + str(e.value)
    assert isinstance(e.value, ValueError)


def write_xyz(path, xyz, rgb):
    with open(path, "w") as f:
        for p, c in zip(xyz, rgb):
            f.write(f"{p[0]!r} {p[1]!r} {p[2]!r} {c[0]} {c[1]} {c[2]}\n")


def test_nan_in_arrays_is_the_readers_error(binary, tmp_path):
    xyz = np.array([[0.0, 0.0, 0.0], [1.0, np.nan, 0.0], [0.0, 1.0, 0.0]])
    rgb = np.full((3, 3), 128, dtype=np.uint8)
    path = str(tmp_path / "nan.xyz")
    write_xyz(path, xyz, rgb)
    code, _, err = run_cli(binary, "info", path, "--no-lod", check=False)
    assert code == 2
    with pytest.raises(autotour.InputError) as e:
        autotour.Scan.from_arrays(xyz, rgb, name=path)
    assert "autotour: error: " + str(e.value) == err.strip()
    assert "point 1 has a non-finite coordinate (nan)" in str(e.value)
    assert "\n" not in str(e.value)
    with pytest.raises(autotour.InputError, match=r"point 2 has a non-finite coordinate \(inf\)"):
        autotour.Scan.from_arrays(np.array([[0, 0, 0], [1, 1, 1], [np.inf, 0, 0]], dtype=np.float32), rgb)
    kept = autotour.Scan.from_arrays(xyz, rgb, drop_invalid=True, no_lod=True).info()
    assert (kept["points"], kept["dropped"]) == (2, 1)


def test_bad_arrays_are_input_errors():
    with pytest.raises(autotour.InputError, match="xyz must be an N x 3 array, not 4 x 2"):
        autotour.Scan.from_arrays(np.zeros((4, 2)))
    with pytest.raises(autotour.InputError, match="rgb must be an N x 3 array with N = 4"):
        autotour.Scan.from_arrays(np.zeros((4, 3)), np.zeros((3, 3), dtype=np.uint8))
    with pytest.raises(autotour.InputError, match="rgb must be uint8"):
        autotour.Scan.from_arrays(np.zeros((4, 3)), np.zeros((4, 3), dtype=np.int64))
    with pytest.raises(autotour.InputError, match="no points"):
        autotour.Scan.from_arrays(np.zeros((0, 3)))


def random_cloud(n=20000, offset=(0.0, 0.0, 0.0), seed=7):
    """Points on the walls and floor of a 4 x 3 x 2.5 box, coloured by position."""
    rng = np.random.default_rng(seed)
    u = rng.random((n, 3))
    face = rng.integers(0, 5, n)
    xyz = u * [4.0, 3.0, 2.5]
    xyz[face == 0, 2] = 0.0
    xyz[face == 1, 0] = 0.0
    xyz[face == 2, 0] = 4.0
    xyz[face == 3, 1] = 0.0
    xyz[face == 4, 1] = 3.0
    rgb = (np.stack([u[:, 0], u[:, 1], (face / 4.0)], axis=1) * 255).astype(np.uint8)
    return xyz + np.asarray(offset), rgb


BOX_POSE = (2.0, 1.5, 1.2, 20.0, -5.0)


def test_arrays_equal_the_same_points_read_from_a_file(tmp_path):
    # Georeferenced-size coordinates: both must store them relative to the same origin.
    xyz, rgb = random_cloud(offset=(512345.0, 5400123.0, 310.0))
    path = str(tmp_path / "box.xyz")
    write_xyz(path, xyz, rgb)
    from_file = autotour.read_scan(path)
    from_arrays = autotour.Scan.from_arrays(xyz, rgb, name=path)
    a, b = from_file.info(), from_arrays.info()
    assert a["origin"] == b["origin"]
    assert a["origin"][0] == 512000.0 and a["origin"][2] == 0.0  # rounded to 1024 beyond 1024
    for key in ("points", "bbox_min", "bbox_max", "spacing", "spacing_p90", "has_color", "color_bits"):
        assert a[key] == b[key], key
    assert b["format"] == "arrays" and b["lod"]["cache"] is None
    pose = (512347.0, 5400124.5, 311.2, 20.0, -5.0)
    rgb_file, depth_file = from_file.render(pose)
    rgb_arrays, depth_arrays = from_arrays.render(pose)
    assert np.array_equal(rgb_file, rgb_arrays)
    assert np.array_equal(depth_file, depth_arrays)
    assert from_file.probe(pose) == from_arrays.probe(pose)


def test_float_colours_equal_uint8_colours():
    xyz, rgb = random_cloud()
    as_uint8 = autotour.Scan.from_arrays(xyz.astype(np.float32), rgb)
    as_float = autotour.Scan.from_arrays(xyz, rgb / 255.0)  # what Open3D's colours look like
    a, b = as_uint8.info(), as_float.info()
    assert (a["color_source"], a["color_bits"]) == ("rgb8", 8)
    assert (b["color_source"], b["color_bits"]) == ("rgb-float", 32)
    rgb_a, depth_a = as_uint8.render(BOX_POSE)
    rgb_b, depth_b = as_float.render(BOX_POSE)
    assert np.array_equal(rgb_a, rgb_b)
    assert np.array_equal(depth_a, depth_b)
    assert (rgb_a != 255).any(), "the view shows the points"


def test_no_colour_is_the_height_ramp():
    xyz, _ = random_cloud(n=2000)
    info = autotour.Scan.from_arrays(xyz).info()
    assert (info["has_color"], info["color_source"]) == (False, "height-ramp")
    assert any("height ramp" in w for w in info["warnings"])


def shared_file(rel):
    """A file of ../shared/data (AUTOTOUR_SHARED_DATA overrides), or a loud skip when absent."""
    root = os.environ.get("AUTOTOUR_SHARED_DATA") or os.path.join(SOURCE_DIR, "..", "shared", "data")
    path = os.path.join(root, rel)
    if not os.path.exists(path):
        pytest.skip("SKIPPED LOUDLY: %s is absent" % path)
    return path


def test_e57_scan_selects_one_scan(binary, room):
    # PDAL's A_B file: two scans of 2 and 4 points.
    ab = shared_file("peer_e57/pdal_A_B.e57")
    whole = autotour.read_scan(ab, no_lod=True)
    assert len(whole) == 6
    one = autotour.read_scan(ab, no_lod=True, scan=1)
    assert len(one) == 4
    info = one.info()
    assert [s["selected"] for s in info["scans"]] == [False, True]
    assert [s["records"] for s in info["scans"]] == [2, 4]
    assert without_times(info) == without_times(cli_json(binary, "info", ab, "--json", "--no-lod", "--no-suggest",
                                                         "--scan", "1"))
    with pytest.raises(autotour.InputError, match=r"--scan 2: the E57 file has 2 scans \(0 to 1\)"):
        autotour.read_scan(ab, no_lod=True, scan=2)
    with pytest.raises(autotour.InputError, match="this file is not E57"):
        autotour.read_scan(room, no_lod=True, scan=0)
    with pytest.raises(ValueError):
        autotour.read_scan(ab, scan=-1)
