set(AUTOTOUR_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "The shared real scans and peer corpus read by tests (skipped, loudly, when absent)")
include(GoogleTest)
add_library(autotour_test_main STATIC gtest_main.cc test_utils.cc)
target_include_directories(autotour_test_main PUBLIC ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
target_link_libraries(autotour_test_main PUBLIC GTest::gtest GTest::gmock Eigen3::Eigen fmt::fmt)
target_compile_definitions(autotour_test_main PRIVATE
  AUTOTOUR_DEFAULT_SHARED_DATA="${AUTOTOUR_SHARED_DATA}"
  AUTOTOUR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The installed package built into an outside project (tests/install_test.sh). Not under the
# sanitizers: the installed libraries would need the sanitizer runtime in every consumer.
if(NOT AUTOTOUR_SANITIZE)
  add_test(NAME InstallAndBuildExample
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(InstallAndBuildExample PROPERTIES TIMEOUT 600 LABELS "install;no_asan")
endif()
