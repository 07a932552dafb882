"""Views and probes from Python equal the tool's, byte for byte / value for value."""

import threading

import numpy as np
import pytest

import autotour
from conftest import cli_json, read_pfm, read_png, run_cli

POSE = (1.0, 1.0, 1.5, 30.0, -10.0)


def pose_arg(pose):
    return ",".join(repr(float(v)) for v in pose)


def cli_render(binary, tmp_path, room, *args):
    png, pfm = tmp_path / "view.png", tmp_path / "view.pfm"
    run_cli(binary, "render", room, "-o", png, "--depth", pfm, *args)
    return read_png(png), read_pfm(pfm)


def test_render_equals_cli(binary, tmp_path, room, scan):
    rgb, depth = scan.render(POSE)
    assert rgb.shape == (240, 320, 3) and rgb.dtype == np.uint8
    assert depth.shape == (240, 320) and depth.dtype == np.float32
    cli_rgb, cli_depth = cli_render(binary, tmp_path, room, "--pose", pose_arg(POSE))
    assert np.array_equal(rgb, cli_rgb)
    assert np.array_equal(depth, cli_depth)  # +inf on background equals +inf
    assert np.isinf(depth).any() or np.isfinite(depth).all()


def test_render_with_options_equals_cli(binary, tmp_path, room, scan):
    pose = (2.5, 0.5, 1.2, -40.0, 15.0)
    rgb, depth = scan.render(pose, size=(200, 100), fov=75, projection="equirect", splat_scale=2.0,
                             fill_levels=1, point_budget=100000)
    cli_rgb, cli_depth = cli_render(binary, tmp_path, room, "--pose", pose_arg(pose), "--size", "200x100",
                                    "--fov", "75", "--projection", "equirect", "--splat-scale", "2",
                                    "--fill-levels", "1", "--point-budget", "100000")
    assert np.array_equal(rgb, cli_rgb)
    assert np.array_equal(depth, cli_depth)


def test_render_owns_its_buffers(scan):
    rgb, depth = scan.render(POSE)
    del scan  # the arrays keep their memory, not the scan's
    assert rgb.base is not None and depth.base is not None
    assert rgb.flags["C_CONTIGUOUS"] and depth.flags["C_CONTIGUOUS"]
    rgb[0, 0] = 0  # writable


def test_render_from_threads_gives_the_same_view(scan):
    expected = scan.render(POSE)[0]
    results = [None] * 3

    def work(i):
        results[i] = scan.render(POSE)[0]

    threads = [threading.Thread(target=work, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        assert np.array_equal(r, expected)


def test_probe_equals_cli(binary, room, scan):
    cli = cli_json(binary, "probe", room, "--pose", pose_arg(POSE), "--json")
    py = scan.probe(POSE)
    assert set(py) == {"entropy", "grad6", "hess6", "grad5", "hess5", "obstacle_cost", "obstacle_grad6",
                       "obstacles", "coverage"}
    assert py == cli  # the same doubles: the tool's JSON prints them round-trip exact


def test_probe_with_options_equals_cli(binary, room, scan):
    pose = (3.0, 2.0, 1.0, 100.0, 5.0)
    cli = cli_json(binary, "probe", room, "--pose", pose_arg(pose), "--json", "--bins", "16", "--spline",
                   "quadratic", "--blur", "1.5", "--hessian", "probability", "--radius", "0.5", "--voxel", "0",
                   "--size", "160x120", "--fov", "90")
    py = scan.probe(pose, bins=16, spline="quadratic", blur=1.5, hessian="probability", radius=0.5, voxel=0,
                    size=(160, 120), fov=90)
    assert py == cli


def test_bad_arguments_are_input_errors(scan):
    with pytest.raises(autotour.InputError, match=r"tilt must be strictly between -90 and 90 degrees, got 90 .*\(pose\)$"):
        scan.render((0, 0, 1, 0, 90))
    with pytest.raises(autotour.InputError, match=r"a pose is 5 numbers"):
        scan.render((0, 0, 1))
    with pytest.raises(autotour.InputError, match=r"field of view must be in \(0, 180\) degrees \(fov\)"):
        scan.render(POSE, fov=180)
    with pytest.raises(autotour.InputError, match=r"'fisheye' is not one of: pinhole, equirect \(projection\)"):
        scan.render(POSE, projection="fisheye")
    with pytest.raises(autotour.InputError, match=r"spline must be"):
        scan.probe(POSE, spline="linear")
    with pytest.raises(autotour.InputError, match=r"up vector must be finite and non-zero"):
        scan.probe(POSE, up=(0, 0, 0))
