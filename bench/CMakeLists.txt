# Benchmarks: each prints figures measured side by side in one run; results go to RESULTS.md.
find_package(Open3D QUIET)
add_executable(load_bench load_bench.cc)
target_link_libraries(load_bench PRIVATE autotour_io autotour_warnings)
if(Open3D_FOUND)
  target_link_libraries(load_bench PRIVATE Open3D::Open3D)
  target_compile_definitions(load_bench PRIVATE AUTOTOUR_HAVE_OPEN3D)
endif()

add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE autotour_render autotour_io autotour_warnings)

# Radius search: SpatialGrid vs nanoflann (header-only, optional: libnanoflann-dev) vs Open3D's
# KDTreeFlann (optional) vs brute force, and ObstacleField::Evaluate, on the shared cathedral.
add_executable(radius_bench radius_bench.cc)
target_link_libraries(radius_bench PRIVATE autotour_features autotour_io autotour_synth
                      autotour_warnings)
target_compile_definitions(radius_bench PRIVATE
  AUTOTOUR_DEFAULT_SCAN="${PROJECT_SOURCE_DIR}/../shared/data/cathedral_sibenik/sibenik.ply")
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp)
if(NANOFLANN_INCLUDE_DIR)
  target_include_directories(radius_bench SYSTEM PRIVATE ${NANOFLANN_INCLUDE_DIR})
  target_compile_definitions(radius_bench PRIVATE AUTOTOUR_HAVE_NANOFLANN)
endif()
if(Open3D_FOUND)
  target_link_libraries(radius_bench PRIVATE Open3D::Open3D)
  target_compile_definitions(radius_bench PRIVATE AUTOTOUR_HAVE_OPEN3D)
endif()

add_executable(entropy_bench entropy_bench.cc)
target_link_libraries(entropy_bench PRIVATE autotour_features autotour_io autotour_warnings)

# LOD octree (issue 6): quality vs the full render, build throughput, control steps per second.
add_executable(lod_bench lod_bench.cc)
target_link_libraries(lod_bench PRIVATE autotour_control autotour_io autotour_warnings)

# The 1 M / 10 M / 100 M point scans of the LOD benchmark, made from a real scan.
add_executable(make_big_scan make_big_scan.cc)
target_link_libraries(make_big_scan PRIVATE autotour_io autotour_warnings)
