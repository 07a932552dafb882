# autotour_module(NAME SOURCES ... DEPS ... TESTS ...)
# One library target per folder (autotour_<NAME>), its tests beside it, all linked to the shared
# gtest main (tests/gtest_main.cc). Test executables are named <NAME>_tests and registered in ctest
# with gtest_discover_tests so every TEST shows up by name.
#
# Each library is also autotour::<NAME> (an alias in the build tree, the exported name once
# installed: cmake/autotour_install.cmake), and records itself in AUTOTOUR_LIBRARIES.
function(autotour_module NAME)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS;TESTS;TEST_DEPS" ${ARGN})
  add_library(autotour_${NAME} STATIC ${M_SOURCES})
  add_library(autotour::${NAME} ALIAS autotour_${NAME})
  set_target_properties(autotour_${NAME} PROPERTIES EXPORT_NAME ${NAME} POSITION_INDEPENDENT_CODE ON)
  set_property(GLOBAL APPEND PROPERTY AUTOTOUR_LIBRARIES autotour_${NAME})
  target_include_directories(autotour_${NAME} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
                             $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include> $<INSTALL_INTERFACE:include>)
  target_link_libraries(autotour_${NAME} PUBLIC ${M_DEPS} PRIVATE autotour_warnings)
  if(AUTOTOUR_BUILD_TESTS AND M_TESTS)
    add_executable(${NAME}_tests ${M_TESTS})
    target_link_libraries(${NAME}_tests PRIVATE autotour_${NAME} autotour_test_main ${M_TEST_DEPS}
                          autotour_warnings)
    gtest_discover_tests(${NAME}_tests DISCOVERY_TIMEOUT 60
                         PROPERTIES ENVIRONMENT "AUTOTOUR_SHARED_DATA=${AUTOTOUR_SHARED_DATA}")
  endif()
endfunction()
