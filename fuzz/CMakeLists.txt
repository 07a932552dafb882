# libFuzzer targets (configured only with -DAUTOTOUR_FUZZ=ON and clang; see scripts/fuzz.sh).
# One target per reader, one for ReadScan's dispatch, one for the config parser, one for a COPC
# file read through its octree. The whole project is compiled with -fsanitize=address,undefined by
# the top-level CMakeLists.txt; the libraries the fuzzers drive (core, cloud, io, tour's config
# parser, pipeline's COPC octree) are also instrumented for coverage here, and only these
# executables link the libFuzzer main.
foreach(lib autotour_core autotour_cloud autotour_io autotour_tour autotour_pipeline)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()
function(autotour_fuzz_target NAME)
  cmake_parse_arguments(F "" "" "DEPS" ${ARGN})
  add_executable(${NAME} ${NAME}.cc)
  target_include_directories(${NAME} PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
  target_link_libraries(${NAME} PRIVATE ${F_DEPS} autotour_warnings)
  target_link_options(${NAME} PRIVATE -fsanitize=fuzzer)
endfunction()

autotour_fuzz_target(ply_fuzz DEPS autotour_io)
autotour_fuzz_target(pcd_fuzz DEPS autotour_io)
autotour_fuzz_target(las_fuzz DEPS autotour_io)
autotour_fuzz_target(laz_fuzz DEPS autotour_io)
autotour_fuzz_target(e57_fuzz DEPS autotour_io)
autotour_fuzz_target(text_fuzz DEPS autotour_io)
autotour_fuzz_target(read_scan_fuzz DEPS autotour_io)
autotour_fuzz_target(layered_chunk_fuzz DEPS autotour_io)
autotour_fuzz_target(config_fuzz DEPS autotour_tour)
autotour_fuzz_target(copc_fuzz DEPS autotour_pipeline)
