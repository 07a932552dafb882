#!/usr/bin/env bash
# Installs the Debian packages autotour needs (idempotent; silent when everything is there).
# Usage: scripts/install_deps.sh [--bench] [--tests]   (--bench: what the benchmarks compare
# against; --tests: the real programs the tests read our outputs back with)
set -euo pipefail
packages=(build-essential cmake ninja-build ccache pkg-config libeigen3-dev libcli11-dev
          nlohmann-json3-dev libspdlog-dev libfmt-dev libpng-dev googletest libgtest-dev
          libgmock-dev ffmpeg clang libclang-rt-14-dev clang-format
          # the E57 reader's XML section (io/e57)
          libpugixml-dev
          # test-only: OpenCV's Farneback flow for the independent check of the regulated optical
          # flow (flow_crosscheck_tests); the library and the tool never link it.
          libopencv-core-dev libopencv-imgproc-dev libopencv-video-dev
          # the Python module (python/, AUTOTOUR_PYTHON) and its tests: pybind11, the headers of
          # Debian's python3, NumPy (the module's arrays) and pytest (ctest -L python).
          pybind11-dev python3-dev python3-numpy python3-pytest)
for arg in "$@"; do
  case "$arg" in
    # the peers the benchmarks compare against
    --bench) packages+=(libopen3d-dev libnanoflann-dev) ;;
    # test-only, large: the real tools that read `autotour export`'s files back (COLMAP 3.8's
    # model_analyzer and model_converter, Open3D's Python reader, Blender 3.4 running the camera
    # script; Cli.ExportsReadByColmapAndOpen3d, Cli.ExportBlenderScriptBuildsTheCamera). The
    # quick start does not need them; scripts/test.sh installs them.
    --tests) packages+=(colmap python3-open3d blender) ;;
    *) echo "install_deps.sh: unknown option '$arg' (--bench, --tests)" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [[ ${#missing[@]} -eq 0 ]]; then exit 0; fi
echo "autotour: installing Debian packages: ${missing[*]}" >&2
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
