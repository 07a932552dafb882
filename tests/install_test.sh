#!/usr/bin/env bash
# The installed package as an outside project sees it (ctest: InstallAndBuildExample):
#   cmake --install BUILD --prefix P; examples/cpp configured and built against P with
#   find_package(autotour); its 100-step tour equals the installed tool's, byte for byte; and, when
#   the build made the Python module, `import autotour` from P's site-packages alone.
# Usage: tests/install_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$2" && pwd)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/autotour_install.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
fail() { echo "install_test: FAIL: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$tmp/prefix" >"$tmp/install.log" || { cat "$tmp/install.log"; fail "cmake --install"; }
prefix="$tmp/prefix"
[[ -x "$prefix/bin/autotour" ]] || fail "no bin/autotour"
[[ -f "$prefix/include/autotour/autotour.h" ]] || fail "no umbrella header"
[[ -f "$prefix/include/autotour/version.h" ]] || fail "no version.h"
[[ -f "$prefix/lib/cmake/autotour/autotourConfig.cmake" ]] || fail "no package config"
# Internal headers stay out: a reader's byte helpers, test helpers.
for internal in io/binary.h io/lzf.h io/io_test_utils.h tour/tour_test_utils.h control/control_test_scenes.h; do
  [[ ! -e "$prefix/include/autotour/$internal" ]] || fail "internal header installed: $internal"
done
# No path of the build tree in the installed package (it must work once the build is gone).
if grep -rl "$build\|$src/src" "$prefix/lib/cmake/autotour" >/dev/null; then fail "build paths in the package"; fi

generator=()
if command -v ninja >/dev/null; then generator=(-G Ninja); fi
cmake -S "$src/examples/cpp" -B "$tmp/example" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" >"$tmp/configure.log" 2>&1 || { cat "$tmp/configure.log"; fail "configure examples/cpp"; }
cmake --build "$tmp/example" >"$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; fail "build examples/cpp"; }

cp "$src/data/sample/room.ply" "$tmp/room.ply"
"$tmp/example/autotour_example" "$tmp/room.ply" "$tmp/out" 100 >"$tmp/example.log" 2>&1 ||
  { cat "$tmp/example.log"; fail "autotour_example"; }
cat "$tmp/example.log"
grep -Eq "^scan: [0-9]+ points" "$tmp/example.log" || fail "no scan line"
grep -q "^step 100: " "$tmp/example.log" || fail "the progress callback did not report step 100"
grep -q "^done: 100 steps" "$tmp/example.log" || fail "the tour did not run 100 steps"
[[ -s "$tmp/out/view.png" ]] || fail "no view.png"
# The library's tour is the tool's tour.
"$prefix/bin/autotour" -q explore "$tmp/room.ply" --steps 100 --out "$tmp/cli" --no-video --no-report ||
  fail "autotour explore"
cmp "$tmp/out/tour/trajectory.tum" "$tmp/cli/trajectory.tum" || fail "the example's trajectory differs from the tool's"
[[ $(wc -l <"$tmp/cli/trajectory.tum") -ge 100 ]] || fail "short trajectory"

# The Python module, when this build made one (python/CMakeLists.txt): installed under the prefix
# and importable from there alone. The build tree is not moved away (ctest may run the Python tests
# beside this one): PYTHONPATH names only the prefix, and the module has no run path into the build.
python_note=""
if [[ -f "$build/python/module.env" ]]; then
  python="" site=""
  # shellcheck disable=SC1091
  source "$build/python/module.env"  # python=..., site=... (python/CMakeLists.txt)
  [[ "$site" == /* ]] || site="$prefix/$site"
  module=$(compgen -G "$site/autotour/_autotour*.so" | head -1) || fail "no Python module in $site/autotour"
  [[ -f "$site/autotour/__init__.py" ]] || fail "no $site/autotour/__init__.py"
  if readelf -d "$module" | grep -E "R(UN)?PATH" | grep -q "$build"; then fail "the module's run path names the build"; fi
  (cd "$tmp" && env -u PYTHONHOME PYTHONPATH="$site" PYTHONNOUSERSITE=1 "$python" -c '
import sys, autotour
assert autotour.__file__.startswith(sys.argv[1]), autotour.__file__
assert autotour._autotour.__file__.startswith(sys.argv[1]), autotour._autotour.__file__
scan = autotour.read_scan(sys.argv[2])
rgb, depth = scan.render((1, 1, 1.5, 30, -10))
assert rgb.shape == (240, 320, 3)
print(autotour.__version__)' "$site" "$tmp/room.ply") >"$tmp/python.log" 2>&1 ||
    { cat "$tmp/python.log"; fail "import autotour from $site"; }
  [[ "$(tail -1 "$tmp/python.log")" == "$("$prefix/bin/autotour" --version | sed 's/^autotour //')" ]] ||
    fail "the installed module's version is not the tool's"
  python_note=", Python module imported from $site"
fi
echo "install_test: OK (installed into $prefix, example built and run, trajectory equal to the tool's$python_note)"
