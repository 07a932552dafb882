"""Tours from Python equal the tool's, stop cleanly (callback, exception, Ctrl-C) and refuse bad
options with the CLI's message."""

import gc
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import autotour
from conftest import run_cli


def read(path):
    with open(path, "rb") as f:
        return f.read()


def lines(path):
    return read(path).decode().splitlines()


def check_outputs(out, steps, interrupted):
    """The outputs of a tour that ended (finished or stopped): valid and of `steps` steps."""
    summary = json.load(open(os.path.join(out, "summary.json")))
    assert summary["steps"] == steps
    assert summary["interrupted"] is interrupted
    assert summary["finished"] is True
    assert len(lines(os.path.join(out, "trajectory.tum"))) == steps
    assert len(lines(os.path.join(out, "metrics.csv"))) == steps + 1  # + the header
    return summary


def test_tour_equals_cli(binary, tmp_path, room, scan):
    run_cli(binary, "explore", room, "--steps", 100, "--out", tmp_path / "cli", "--no-video", "--no-report")
    tour = scan.explore(steps=100, out=tmp_path / "py")
    assert read(tmp_path / "py" / "trajectory.tum") == read(tmp_path / "cli" / "trajectory.tum")
    assert read(tmp_path / "py" / "metrics.csv") == read(tmp_path / "cli" / "metrics.csv")
    assert tour.steps == 100 and tour.termination == "steps" and tour.interrupted is False
    assert tour.trajectory.shape == (100, 8) and tour.trajectory.dtype == np.float64
    assert np.allclose(tour.trajectory[:, 0], np.arange(100) / 25.0)
    assert np.allclose(np.linalg.norm(tour.trajectory[:, 4:], axis=1), 1.0, atol=1e-6)
    assert set(tour.metrics) >= {"step", "phase", "entropy", "flow_mean", "x", "y", "z"}
    assert np.array_equal(tour.metrics["step"], np.arange(100))
    assert tour.metrics["phase"].dtype.kind == "U"
    assert np.isnan(tour.metrics["flow_cosine"][0])
    assert tour.summary["steps"] == 100 and tour.summary["options"]["steps"] == 100
    cli_summary = json.load(open(tmp_path / "cli" / "summary.json"))
    assert tour.summary["options"]["camera"] == cli_summary["options"]["camera"]
    assert tour.summary["statistics"] == cli_summary["statistics"]


def test_up_auto_is_the_clis_and_a_given_up_is_kept(tmp_path, scan):
    auto = scan.explore(steps=2, out=tmp_path / "auto")
    assert auto.summary["options"]["camera"]["up_auto"]["method"] == "planes"
    assert np.allclose(auto.summary["options"]["camera"]["up"], [0, 0, 1], atol=0.01)
    given = scan.explore(steps=2, out=tmp_path / "given", up=(0, 0, 1))
    assert "up_auto" not in given.summary["options"]["camera"]
    assert given.summary["options"]["camera"]["up"] == [0, 0, 1]
    with pytest.raises(autotour.InputError, match="up must be"):
        scan.explore(steps=2, out=tmp_path / "bad", up="down")


def test_export_equals_cli(binary, tmp_path, scan):
    tour = scan.explore(steps=4, out=tmp_path / "tour", start=(1.0, 2.5, 1.6, 0, 0))
    r = tour.export("colmap", tmp_path / "py", size=(160, 120), points=1000)
    assert r["poses"] == 4 and r["images"] == 4 and 0 < r["points"] <= 1000
    run_cli(binary, "export", tmp_path / "tour", "--format", "colmap", "--size", "160x120",
            "--points", 1000, "-o", tmp_path / "cli")
    for name in ("cameras.txt", "images.txt", "points3D.txt"):
        assert read(tmp_path / "py" / "sparse" / "0" / name) == read(tmp_path / "cli" / "sparse" / "0" / name)
    assert read(tmp_path / "py" / "images" / "000003.png") == read(tmp_path / "cli" / "images" / "000003.png")
    with pytest.raises(autotour.InputError, match="format must be one of"):
        tour.export("ply", tmp_path / "x")
    with pytest.raises(autotour.InputError, match="exists"):
        tour.export("colmap", tmp_path / "py")


def test_tour_with_options_equals_cli(binary, tmp_path, room, scan):
    run_cli(binary, "explore", room, "--steps", 40, "--out", tmp_path / "cli", "--no-video", "--no-report",
            "--start", "1.0,1.0,1.5,30.0,-10.0", "--mode", "max", "--flow", "2", "--size", "160x120", "--fov", "70")
    tour = scan.explore(start=(1, 1, 1.5, 30, -10), steps=40, mode="max", out=tmp_path / "py", size=(160, 120),
                        fov=70, controller__flow=2.0)
    assert read(tmp_path / "py" / "trajectory.tum") == read(tmp_path / "cli" / "trajectory.tum")
    assert tour.summary["options"]["controller"]["flow"] == 2.0
    assert tour.summary["options"]["mode"] == "max"


def test_seed_is_the_clis(binary, tmp_path, room, scan):
    # --seed changes the spacing estimate's sample too: the scan is read again for this tour.
    run_cli(binary, "explore", room, "--steps", 5, "--seed", 3, "--out", tmp_path / "cli", "--no-video", "--no-report")
    tour = scan.explore(steps=5, seed=3, out=tmp_path / "py")
    assert read(tmp_path / "py" / "trajectory.tum") == read(tmp_path / "cli" / "trajectory.tum")
    cli = json.load(open(tmp_path / "cli" / "summary.json"))
    assert tour.summary["options"]["spacing"]["seed"] == 3
    assert tour.summary["scene"]["spacing"] == cli["scene"]["spacing"]


def test_options_as_config_dict_and_dotted_keys(tmp_path, scan):
    tour = scan.explore(start=(1, 1, 1.5, 30, -10), steps=3, out=tmp_path / "a",
                        config={"controller": {"flow": 2.5}, "entropy.bins": 24}, **{"obstacles.radius": 0.8})
    o = tour.summary["options"]
    assert (o["controller"]["flow"], o["entropy"]["bins"], o["obstacles"]["radius"]) == (2.5, 24, 0.8)
    # Keyword arguments win over config; steps over both.
    tour = scan.explore(start=(1, 1, 1.5, 30, -10), steps=2, out=tmp_path / "b", config={"steps": 9, "leave": "frontier"},
                        leave="entropy")
    assert tour.summary["options"]["leave"] == "entropy" and tour.steps == 2


def test_unknown_or_mistyped_option_names_the_key(tmp_path, scan):
    with pytest.raises(autotour.InputError, match=r"^unknown option 'controller\.flw' \(explore options\)$"):
        scan.explore(steps=1, out=tmp_path / "a", controller__flw=2.0)
    with pytest.raises(autotour.InputError, match=r"^option 'controller\.flow' must be a number, not \"fast\""):
        scan.explore(steps=1, out=tmp_path / "b", controller__flow="fast")
    with pytest.raises(autotour.InputError, match=r"^unknown option 'nonsense'"):
        scan.explore(steps=1, out=tmp_path / "c", config={"nonsense": 1})
    with pytest.raises(autotour.InputError, match=r"mode must be 'max', 'min' or 'alternate'"):
        scan.explore(steps=1, out=tmp_path / "d", mode="maximum")


def test_cli_option_error_is_the_same(binary, tmp_path, room, scan):
    config = tmp_path / "bad.json"
    config.write_text('{"controller": {"flow": -1}}')
    code, _, err = run_cli(binary, "explore", room, "--steps", 1, "--out", tmp_path / "cli", "--config", config,
                           check=False)
    assert code == 2
    with pytest.raises(autotour.InputError) as e:
        scan.explore(steps=1, out=tmp_path / "py", controller__flow=-1.0)
    # The same reason; the CLI names its config file where Python says "explore options".
    assert err.strip().replace(str(config), "explore options") == "autotour: error: " + str(e.value)


def test_out_dir_not_empty_is_refused(tmp_path, scan):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "trajectory.tum").write_text("x\n")
    with pytest.raises(autotour.InputError, match=r"full"):
        scan.explore(steps=1, out=tmp_path / "full")
    tour = scan.explore(start=(1, 1, 1.5, 30, -10), steps=1, out=tmp_path / "full", force=True)
    assert tour.steps == 1


@pytest.mark.parametrize("k", [1, 7])
def test_callback_stops_the_tour_at_step_k(tmp_path, scan, k):
    seen = []

    def callback(record):
        seen.append(record)
        return record["step"] + 1 < k

    tour = scan.explore(start=(1, 1, 1.5, 30, -10), steps=50, out=tmp_path / "t", callback=callback)
    assert [r["step"] for r in seen] == list(range(k))
    assert tour.steps == k and tour.interrupted is True
    check_outputs(tour.out, k, interrupted=True)
    r = seen[0]
    assert set(r) >= {"step", "phase", "pose", "entropy", "flow_mean", "coverage", "surface_seen"}
    assert r["pose"] == pytest.approx((1, 1, 1.5, 30, -10))
    assert r["phase"] == "max"
    # The records are the metrics' rows.
    assert tour.metrics["entropy"] == pytest.approx([s["entropy"] for s in seen], abs=1e-6)


def test_callback_exception_stops_the_tour_and_is_raised(tmp_path, scan):
    def callback(record):
        if record["step"] == 3:
            raise RuntimeError("enough")

    with pytest.raises(RuntimeError, match="enough"):
        scan.explore(start=(1, 1, 1.5, 30, -10), steps=50, out=tmp_path / "t", callback=callback)
    check_outputs(str(tmp_path / "t"), 4, interrupted=True)


def test_stopped_tour_resumes_to_the_uninterrupted_one(tmp_path, room, scan):
    full = scan.explore(start=(1, 1, 1.5, 30, -10), steps=20, out=tmp_path / "full")
    scan.explore(start=(1, 1, 1.5, 30, -10), steps=20, out=tmp_path / "part", callback=lambda r: r["step"] < 8)
    assert len(lines(tmp_path / "part" / "trajectory.tum")) == 9
    resumed = autotour.resume(tmp_path / "part")
    assert resumed.steps == 20 and resumed.interrupted is False
    assert read(tmp_path / "part" / "trajectory.tum") == read(tmp_path / "full" / "trajectory.tum")
    assert full.steps == 20


def test_arrays_tour_cannot_resume(tmp_path):
    from test_scan import random_cloud
    xyz, rgb = random_cloud()
    scan = autotour.Scan.from_arrays(xyz, rgb)
    tour = scan.explore(start=(2, 1.5, 1.2, 20, -5), steps=5, out=tmp_path / "t", callback=lambda r: r["step"] < 2)
    assert tour.steps == 3
    with pytest.raises(autotour.InputError, match="not read from a file"):
        autotour.resume(tmp_path / "t")


def test_temporary_out_lives_with_the_tour(scan):
    tour = scan.explore(start=(1, 1, 1.5, 30, -10), steps=2)
    out = tour.out
    assert os.path.isfile(os.path.join(out, "trajectory.tum"))
    assert tour.trajectory.shape == (2, 8)
    del tour
    gc.collect()
    assert not os.path.exists(out)
    kept = scan.explore(start=(1, 1, 1.5, 30, -10), steps=1)
    path = kept.keep()
    del kept
    gc.collect()
    assert os.path.isfile(os.path.join(path, "summary.json"))


# Ctrl-C: SIGINT arrives while the tour runs in C++ (sent by another process once three steps are
# written); the tour stops after its step, writes valid outputs, then KeyboardInterrupt is raised.
CTRL_C = textwrap.dedent("""
    import json, os, signal, subprocess, sys
    import autotour
    autotour.set_log_level("warn")
    scan = autotour.read_scan(sys.argv[1])
    out = sys.argv[2]
    trajectory = os.path.join(out, "trajectory.tum")
    # A watcher process: waits for the third trajectory line, then sends SIGINT to this one.
    watcher = subprocess.Popen([sys.executable, "-c", '''
    import os, signal, sys, time
    path, pid = sys.argv[1], int(sys.argv[2])
    while not (os.path.exists(path) and open(path).read().count("\\\\n") >= 3):
        time.sleep(0.01)
    os.kill(pid, signal.SIGINT)
    ''', trajectory, str(os.getpid())])
    try:
        tour = scan.explore(start=(1, 1, 1.5, 30, -10), steps=3000, out=out)
        print(json.dumps({"raised": False}))
    except KeyboardInterrupt:
        print(json.dumps({"raised": True}))
    watcher.wait()
""")


def test_ctrl_c_stops_the_tour_cleanly(tmp_path, room):
    script = tmp_path / "ctrl_c.py"
    script.write_text(CTRL_C)
    out = tmp_path / "t"
    p = subprocess.run([sys.executable, str(script), room, str(out)], capture_output=True, text=True, timeout=600,
                       env=os.environ)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout.strip().splitlines()[-1]) == {"raised": True}
    summary = json.load(open(out / "summary.json"))
    assert summary["interrupted"] is True and summary["finished"] is True
    steps = summary["steps"]
    assert 3 <= steps < 3000
    check_outputs(str(out), steps, interrupted=True)


def test_callback_may_render_but_not_probe_the_touring_scan(tmp_path, scan):
    views = []

    def callback(record):
        views.append(scan.render(record["pose"], size=(32, 24))[0])  # reads the scan only
        if record["step"] == 2:
            scan.probe(record["pose"])  # would wait for the tour's own lock

    with pytest.raises(autotour.InputError, match="busy with a tour on this thread"):
        scan.explore(start=(1, 1, 1.5, 30, -10), steps=10, out=tmp_path / "t", callback=callback)
    assert len(views) == 3 and views[0].shape == (24, 32, 3)
    check_outputs(str(tmp_path / "t"), 3, interrupted=True)
    assert scan.probe((1, 1, 1.5, 30, -10))["entropy"] > 0  # the lock was given back


def test_arrays_scan_refuses_another_spacing_seed(tmp_path):
    from test_scan import random_cloud
    xyz, rgb = random_cloud(n=5000)
    scan = autotour.Scan.from_arrays(xyz, rgb)
    with pytest.raises(autotour.InputError, match=r"seed and the spacing\.\* options"):
        scan.explore(start=(2, 1.5, 1.2, 20, -5), steps=1, out=tmp_path / "t", seed=3)
