set(AUTOTOUR_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "The shared real scans and peer corpus read by tests (skipped, loudly, when absent)")
include(GoogleTest)
add_library(autotour_test_main STATIC gtest_main.cc test_utils.cc)
target_include_directories(autotour_test_main PUBLIC ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
target_link_libraries(autotour_test_main PUBLIC GTest::gtest GTest::gmock Eigen3::Eigen fmt::fmt)
target_compile_definitions(autotour_test_main PRIVATE
  AUTOTOUR_DEFAULT_SHARED_DATA="${AUTOTOUR_SHARED_DATA}"
  AUTOTOUR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
