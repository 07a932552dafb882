"""ctest python_example: runs examples/python/example.py on a copy of the sample room and checks
what it prints and writes; its tour must be the tool's, byte for byte.

    run_example.py EXAMPLE   (AUTOTOUR_BINARY, AUTOTOUR_SOURCE_DIR and PYTHONPATH from ctest)"""

import os
import re
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
from conftest import read_png  # noqa: E402


def fail(why):
    sys.exit(f"python_example: FAIL: {why}")


def main():
    example = sys.argv[1]
    binary = os.environ["AUTOTOUR_BINARY"]
    with tempfile.TemporaryDirectory(prefix="autotour-example-") as tmp:
        room = os.path.join(tmp, "room.ply")
        shutil.copy(os.path.join(os.environ["AUTOTOUR_SOURCE_DIR"], "data", "sample", "room.ply"), room)
        out = os.path.join(tmp, "out")
        p = subprocess.run([sys.executable, example, room, out, "100"], capture_output=True, text=True)
        print(p.stdout, end="")
        if p.returncode != 0:
            fail(f"the example exited with {p.returncode}: {p.stderr}")
        log = p.stdout.splitlines()
        if not any(re.match(r"^scan: \d+ points", line) for line in log):
            fail("no scan line")
        if not any(line.startswith("view: entropy ") for line in log):
            fail("no view line")
        for k in (25, 50, 75, 100):
            if not any(line.startswith(f"step {k}: ") for line in log):
                fail(f"the progress callback did not report step {k}")
        if "done: 100 steps, termination steps" not in log:
            fail("the tour did not run 100 steps")
        if not any(line.startswith("plot: ") for line in log):
            fail("no plot line (a plot or the message that matplotlib is missing)")
        view = read_png(os.path.join(out, "view.png"))
        if view.shape != (240, 320, 3) or (view == 255).all():
            fail("view.png is not a 320x240 view of the scan")
        cli = os.path.join(tmp, "cli")
        subprocess.run([binary, "-q", "explore", room, "--steps", "100", "--out", cli, "--no-video", "--no-report"],
                       check=True, stdin=subprocess.DEVNULL)
        with open(os.path.join(out, "tour", "trajectory.tum"), "rb") as a, \
                open(os.path.join(cli, "trajectory.tum"), "rb") as b:
            if a.read() != b.read():
                fail("the example's trajectory differs from the tool's")
    print("python_example: OK (view written, 100 steps reported, trajectory equal to the tool's)")


if __name__ == "__main__":
    main()
