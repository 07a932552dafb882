add_executable(autotour main.cc camera_args.cc info_command.cc render_command.cc probe_command.cc
                        explore_command.cc export_command.cc)
target_include_directories(autotour PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(autotour PRIVATE autotour_pipeline CLI11::CLI11 nlohmann_json::nlohmann_json
                      autotour_warnings)
set_target_properties(autotour PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

if(AUTOTOUR_BUILD_TESTS)
  add_executable(cli_tests cli_test.cc)
  target_link_libraries(cli_tests PRIVATE autotour_test_main nlohmann_json::nlohmann_json autotour_warnings)
  target_compile_definitions(cli_tests PRIVATE AUTOTOUR_BINARY="$<TARGET_FILE:autotour>")
  add_dependencies(cli_tests autotour)
  gtest_discover_tests(cli_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "AUTOTOUR_SHARED_DATA=${AUTOTOUR_SHARED_DATA}")
endif()

# Tours of the real scans in ../shared/data (a minute; skipped loudly without the data; label
# no_asan: not run under the sanitizers, where they take ten times longer).
if(AUTOTOUR_BUILD_TESTS)
  add_executable(real_tour_tests real_tour_test.cc)
  target_link_libraries(real_tour_tests PRIVATE autotour_test_main autotour_pipeline nlohmann_json::nlohmann_json
                        Eigen3::Eigen autotour_warnings)
  target_compile_definitions(real_tour_tests PRIVATE AUTOTOUR_BINARY="$<TARGET_FILE:autotour>"
                             AUTOTOUR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(real_tour_tests autotour)
  gtest_discover_tests(real_tour_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "AUTOTOUR_SHARED_DATA=${AUTOTOUR_SHARED_DATA}" LABELS no_asan)
endif()
