"""autotour: a virtual camera explores a dense coloured point cloud by maximising the photometric
entropy of its view (docs/python.md).

    import autotour
    scan = autotour.read_scan("room.ply")
    rgb, depth = scan.render((0.5, 0.2, 1.4, 30, -10))     # x, y, z, pan_deg, tilt_deg
    tour = scan.explore(steps=100, callback=lambda r: print(r["step"], r["entropy"]))
    tour.trajectory        # N x 8: time tx ty tz qx qy qz qw (trajectory.tum)

Every call gives what the command line gives for the same arguments (`autotour info --json`,
`render`, `probe --json`, `explore`), byte for byte. Bad input raises autotour.InputError (a
ValueError) with the CLI's one-line message without its "autotour: error: " prefix.
"""

import csv as _csv
import json as _json
import os as _os
import tempfile as _tempfile

import numpy as _np

from . import _autotour

__version__ = _autotour.__version__
InputError = _autotour.InputError
_DEFAULTS = _autotour.DEFAULTS

__all__ = ["read_scan", "resume", "set_log_level", "Scan", "Tour", "InputError", "__version__"]


def set_log_level(level):
    """Sets what the library logs on stderr: "quiet" (errors only), "warn", "info" (the CLI's
    default) or "debug"."""
    _autotour.set_log_level(level)


def read_scan(path, drop_invalid=False, strict=False, no_lod=False, cache="", scan=None):
    """Opens the scan file `path` (PLY, PCD, LAS, E57, XYZ/TXT/PTS/CSV) and returns a Scan.

    The reader options are the CLI's: drop_invalid (--drop-invalid: drop points with NaN/Inf
    coordinates instead of rejecting the file), strict (--strict: header anomalies are errors),
    no_lod (--no-lod: render every point instead of the level-of-detail octree), cache (--cache:
    the directory of the LOD cache; "" = beside the scan, else ~/.cache/autotour), scan (--scan:
    the index of one scan of an E57 file, as info()["scans"] lists them; None = every scan, each
    moved by its pose into one cloud). Raises InputError for a missing, unreadable or malformed
    file, and for a scan index out of range or given for a file that is not E57."""
    if scan is not None and (isinstance(scan, bool) or int(scan) != scan or scan < 0):
        raise ValueError("scan is a scan index, 0 or more (or None: every scan), not %r" % (scan,))
    return Scan(_autotour.read_scan(_os.fspath(path), bool(drop_invalid), bool(strict), bool(no_lod),
                                    _os.fspath(cache), -1 if scan is None else int(scan)))


def resume(out, threads=None):
    """Continues the stopped tour in the directory `out` (`autotour explore --resume`) with the
    options it started with, and returns its Tour. Only tours of scan files can be resumed."""
    result = _autotour.resume(_os.fspath(out), threads)
    return Tour(result["out"], result)


def _pose(pose):
    return [float(v) for v in pose]


class Scan:
    """A scan opened once for any number of views, probes and tours (pipeline::LoadedScene).

    Make one with autotour.read_scan(path) or Scan.from_arrays(xyz, rgb). Poses are
    (x, y, z, pan_deg, tilt_deg): the eye in scene units and the view's pan and tilt in degrees,
    as the CLI's --pose. len(scan) is the number of points."""

    def __init__(self, core):
        if not isinstance(core, _autotour.Scan):
            raise TypeError("use autotour.read_scan(path) or autotour.Scan.from_arrays(xyz, rgb)")
        self._core = core

    @classmethod
    def from_arrays(cls, xyz, rgb=None, name="<arrays>", drop_invalid=False, no_lod=False):
        """A scan of points in memory: xyz an N x 3 array (float32 or float64, world
        coordinates), rgb an N x 3 array of uint8 (0..255) or of floats in 0..1 (Open3D's
        np.asarray(pcd.colors)); None: coloured by a height ramp, as the readers do for scans
        without colour. The points are stored as a file's would be (relative to an origin for
        large coordinates) and indexed by an LOD octree in memory (no_lod: every point). NaN or
        Inf in xyz raise InputError naming the point, as the readers do, unless drop_invalid.
        `name` stands for the path in messages and in info()."""
        return cls(_autotour.from_arrays(_np.asarray(xyz), rgb if rgb is None else _np.asarray(rgb), str(name),
                                         bool(drop_invalid), bool(no_lod)))

    def __len__(self):
        return len(self._core)

    def __repr__(self):
        info = self.info()
        return f"<autotour.Scan {info['path']!r}: {info['points']} points, {info['format']}>"

    def info(self):
        """The scan's description as a dict, the same fields as `autotour info --json`: path,
        format, points, declared_points, dropped, bbox_min, bbox_max, has_color, color_bits,
        color_source, origin, spacing, spacing_p90, spacing_queries, load_seconds, read_seconds,
        spacing_seconds, warnings, lod (None without the octree)."""
        return self._core.info()

    def render(self, pose, size=(320, 240), fov=60.0, up=(0, 0, 1), projection="pinhole", intrinsics=None,
               splat_scale=_DEFAULTS["splat_scale"], fill_levels=_DEFAULTS["fill_levels"],
               point_budget=_DEFAULTS["point_budget"], lod_spacing_px=_DEFAULTS["lod_spacing_px"],
               far=_DEFAULTS["far"], threads=0):
        """Renders the view at `pose` as `autotour render` does (the same bytes): returns
        (rgb, depth), rgb a uint8 H x W x 3 array (background white), depth a float32 H x W array
        (pinhole: z in the camera frame; equirect: range; scene units, +inf on background).

        size (W, H) pixels; fov the horizontal field of view in degrees, or intrinsics
        (fx, fy, cx, cy) in pixels; up the world up vector; projection "pinhole" or "equirect";
        the rest are the CLI's render options (--splat-scale, --fill-levels, --point-budget,
        --lod-spacing-px, --far, --threads). The GIL is released while rendering."""
        return self._core.render(_pose(pose), tuple(size), float(fov), _opt_list(intrinsics), _pose(up),
                                 projection, float(splat_scale), int(fill_levels), int(point_budget),
                                 float(lod_spacing_px), float(far), int(threads))

    def probe(self, pose, size=(320, 240), fov=60.0, up=(0, 0, 1), intrinsics=None, bins=_DEFAULTS["bins"],
              spline="cubic", blur=_DEFAULTS["blur"], hessian="second-order-image", radius=_DEFAULTS["radius"],
              voxel=_DEFAULTS["voxel"], point_budget=_DEFAULTS["point_budget"],
              lod_spacing_px=_DEFAULTS["lod_spacing_px"], threads=0):
        """What the controller sees at `pose`, as `autotour probe --json` prints it (a dict with
        the same keys and values): entropy (bits), grad6, hess6 (of -E in 6 DOF, twist [v, w],
        camera frame), grad5, hess5 (5 DOF: tx, ty, tz, pan, tilt; radians), obstacle_cost,
        obstacle_grad6, obstacles (points within the radius) and coverage.

        The options are the CLI's (--bins, --spline quadratic|cubic, --blur, --hessian
        second-order-image|first-order-image|probability, --radius, --voxel, --point-budget,
        --lod-spacing-px, --threads)."""
        return self._core.probe(_pose(pose), tuple(size), float(fov), _opt_list(intrinsics), _pose(up), int(bins),
                                spline, float(blur), hessian, float(radius), float(voxel), int(point_budget),
                                float(lod_spacing_px), int(threads))

    def explore(self, start=None, steps=None, mode="alternate", out=None, callback=None, force=False,
                size=(320, 240), fov=60.0, up=None, intrinsics=None, seed=None, config=None, **options):
        """Runs a tour on this scan, as `autotour explore` does, and returns its Tour.

        seed: as the CLI's --seed, the seed of the point-spacing sample (spacing.seed, which reads
        the scan again when it changes) and of the automatic start (None: 1, spacing.seed as the
        options say). start: None or "auto" (the automatic start, deterministic for `seed`) or
        (x, y, z, pan_deg, tilt_deg). up: (ux, uy, uz), or "auto" (chosen from the scan as the
        CLI's --up auto does: +Z for LAS, LAZ, COPC and E57, else from its planes); None: "auto"
        with the automatic start, (0, 0, 1) with a given one. steps: the control steps (None: the default cap of 3000; an
        alternate tour ends by itself once the scan is explored). mode: "max", "min" or
        "alternate". out: the output directory (empty or new, unless force); None: a temporary
        directory, deleted when the Tour object is (Tour.keep() keeps it).

        Options are TourConfig's (`autotour explore --print-config` lists them), given as a dict
        `config` (nested or dotted keys, as a --config file) and/or as keyword arguments, where
        "__" stands for the dot: controller__flow=2.0 is "controller.flow": 2.0, and
        **{"controller.flow": 2.0} works too. Keyword arguments win over `config`; steps and mode
        win over both. An unknown key raises InputError naming it. No video and no report unless
        asked for (tour__video=True, tour__report=True).

        callback(record) is called after each step with a dict (step, phase, pose, entropy,
        flow_mean, step_length, coverage, obstacles, nearest_obstacle, surface_seen, recovering,
        to_goal); returning False stops the tour cleanly (outputs valid, summary "interrupted").
        Ctrl-C stops it cleanly too, then raises KeyboardInterrupt; an exception raised by the
        callback stops it and is raised again. The GIL is released while the tour runs."""
        merged = dict(config) if config is not None else {}
        for key, value in options.items():
            merged[key.replace("__", ".")] = value
        tmp = None
        if out is None:
            tmp = _tempfile.TemporaryDirectory(prefix="autotour-tour-")
            out = tmp.name
        start_arg = start if start is None or isinstance(start, str) else _pose(start)
        if up is None:
            auto_up = start is None or (isinstance(start, str) and start == "auto")
            up = (0, 0, 1)
        elif isinstance(up, str):
            if up != "auto":
                raise InputError("up must be (ux, uy, uz) or 'auto', not '%s' (up)" % up)
            auto_up, up = True, (0, 0, 1)
        else:
            auto_up = False
        try:
            result = self._core.explore(start_arg, None if steps is None else int(steps), mode, _os.fspath(out),
                                        callback, merged, bool(force), tuple(size), float(fov),
                                        _opt_list(intrinsics), _pose(up), auto_up,
                                        None if seed is None else int(seed))
        except BaseException:
            if tmp is not None:
                tmp.cleanup()
            raise
        return Tour(result["out"], result, tmp)


def _opt_list(v):
    return None if v is None else [float(x) for x in v]


class Tour:
    """A recorded tour (docs/outputs.md), read from its directory `out`:

    trajectory  N x 8 float64 array, the rows of trajectory.tum: time tx ty tz qx qy qz qw
    metrics     dict of the columns of metrics.csv, each a NumPy array (float64, NaN for an empty
                cell; "phase" and other text columns as str arrays)
    summary     dict of summary.json
    out         the directory
    steps, termination, interrupted: from the run (summary.json says the same)

    A tour written into a temporary directory (explore(out=None)) is deleted with this object,
    unless keep() is called first."""

    def __init__(self, out, result=None, tmp=None):
        self.out = _os.fspath(out)
        self._tmp = tmp
        result = result or {}
        self.steps = result.get("steps")
        self.termination = result.get("termination")
        self.interrupted = result.get("interrupted")
        self.start = result.get("start")
        self._trajectory = self._metrics = self._summary = None

    def __repr__(self):
        return f"<autotour.Tour {self.out!r}: {self.steps} steps, {self.termination}>"

    def keep(self):
        """Keeps the temporary directory of this tour after the object is gone; returns its path."""
        if self._tmp is not None:
            # TemporaryDirectory deletes through its finalizer: detach it.
            self._tmp._finalizer.detach()
            self._tmp = None
        return self.out

    def export(self, format, out, size=None, points=100000, force=False):
        """Writes this tour for other tools, as `autotour export` does (docs/formats.md, "Exports"):
        format "colmap" or "nerfstudio" (a directory: the views rendered along the path at `size`,
        (W, H), default the tour's, and the model), "open3d" (a .json file), "blender" (a .py
        script), "tum" or "csv". points: the scan points of COLMAP's points3D.txt and Blender's
        point mesh. An existing output is refused unless force. Returns a dict: out, poses,
        images, points."""
        return _autotour.export_tour(self.out, str(format), _os.fspath(out),
                                     None if size is None else tuple(size), int(points), bool(force))

    @property
    def trajectory(self):
        if self._trajectory is None:
            path = _os.path.join(self.out, "trajectory.tum")
            rows = _np.loadtxt(path, dtype=_np.float64, comments="#", ndmin=2)
            self._trajectory = rows.reshape(-1, 8)
        return self._trajectory

    @property
    def metrics(self):
        if self._metrics is None:
            with open(_os.path.join(self.out, "metrics.csv"), newline="") as f:
                rows = list(_csv.reader(f))
            header, body = rows[0], rows[1:]
            columns = {}
            for i, name in enumerate(header):
                values = [r[i] for r in body]
                try:
                    # An empty cell is a value the step does not have (NaN, e.g. flow_cosine at step 0).
                    columns[name] = _np.array([float(v) if v != "" else _np.nan for v in values], dtype=_np.float64)
                except ValueError:
                    columns[name] = _np.array(values, dtype=str)
            self._metrics = columns
        return self._metrics

    @property
    def summary(self):
        if self._summary is None:
            with open(_os.path.join(self.out, "summary.json")) as f:
                self._summary = _json.load(f)
        return self._summary
