# Benchmarks: each prints figures measured side by side in one run; results go to RESULTS.md.
# The peers they compare against (Open3D, nanoflann: scripts/install_deps.sh --bench) are optional
# and looked for only with AUTOTOUR_BENCH_PEERS=ON; without them the benchmarks build and measure
# autotour alone. scripts/test.sh compiles both ways (docs/reliability.md, "Build configurations").
if(AUTOTOUR_BENCH_PEERS)
  find_package(Open3D QUIET)
  find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp)
  if(NOT Open3D_FOUND)
    message(WARNING "AUTOTOUR_BENCH_PEERS: Open3D not found, load_bench and radius_bench measure "
                    "without it (scripts/install_deps.sh --bench installs libopen3d-dev)")
  endif()
  if(NOT NANOFLANN_INCLUDE_DIR)
    message(WARNING "AUTOTOUR_BENCH_PEERS: nanoflann not found, radius_bench measures without it "
                    "(scripts/install_deps.sh --bench installs libnanoflann-dev)")
  endif()
else()
  message(STATUS "Benchmark peers (Open3D, nanoflann) not looked for (AUTOTOUR_BENCH_PEERS=OFF)")
endif()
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

# The entropy studies behind docs/entropy.md (measurements printed as tables, not assertions).
add_executable(entropy_studies entropy_studies.cc)
target_link_libraries(entropy_studies PRIVATE autotour_features autotour_io autotour_synth
                      autotour_warnings)
target_compile_definitions(entropy_studies PRIVATE
  AUTOTOUR_DEFAULT_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")

# LOD octree (issue 6): quality vs the full render, build throughput, control steps per second.
add_executable(lod_bench lod_bench.cc)
target_link_libraries(lod_bench PRIVATE autotour_pipeline autotour_warnings)

# The 1 M / 10 M / 100 M point scans of the LOD benchmark, made from a real scan.
add_executable(make_big_scan make_big_scan.cc)
target_link_libraries(make_big_scan PRIVATE autotour_io autotour_warnings)

# LAZ decode vs its uncompressed twin (issue 16); reads ../shared/data/peer_pdal/laz in place.
add_executable(laz_bench laz_bench.cc)
target_link_libraries(laz_bench PRIVATE autotour_io autotour_warnings)
