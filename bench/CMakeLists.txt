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
