"""Interop with Open3D (python3-open3d, optional: skipped when it is not importable): its point
cloud in through np.asarray(pcd.points / pcd.colors), a view out, equal to the same points given as
autotour's own arrays."""

import numpy as np
import pytest

import autotour

o3d = pytest.importorskip("open3d")


def test_open3d_point_cloud_in_view_out(room, scan):
    pcd = o3d.io.read_point_cloud(room)
    assert len(pcd.points) == len(scan)
    xyz, colours = np.asarray(pcd.points), np.asarray(pcd.colors)  # float64 N x 3, colours 0..1
    assert colours.dtype == np.float64 and colours.max() <= 1.0
    from_open3d = autotour.Scan.from_arrays(xyz, colours, name="open3d")
    pose = (1.0, 1.0, 1.5, 30.0, -10.0)
    rgb, depth = from_open3d.render(pose)
    expected_rgb, expected_depth = scan.render(pose)
    # Open3D reads the same float positions and colours c / 255: the same view as the file's.
    assert np.array_equal(rgb, expected_rgb)
    assert np.array_equal(depth, expected_depth)
    # And a view back into Open3D, as an image.
    image = o3d.geometry.Image(np.ascontiguousarray(rgb))
    assert np.asarray(image).shape == (240, 320, 3)
