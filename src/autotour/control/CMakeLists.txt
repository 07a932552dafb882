# control: the hierarchical control step (paper Eq. 17-24) and the explorer (Sec. 3.4).
autotour_module(control
  SOURCES auto_start.cc controller.cc explorer.cc frontier.cc smoothness.cc
  DEPS autotour_features autotour_render autotour_camera autotour_cloud
  TESTS auto_start_test.cc controller_test.cc explorer_test.cc frontier_test.cc smoothness_test.cc
  TEST_DEPS autotour_io autotour_synth)

# The independent check of the regulated optical flow (Farnebäck, paper Fig. 8): its own test
# target, the only one linked to OpenCV, a test-only dependency (cmake/find_opencv_flow.cmake).
if(AUTOTOUR_BUILD_TESTS)
  include(${PROJECT_SOURCE_DIR}/cmake/find_opencv_flow.cmake)
  add_executable(flow_crosscheck_tests flow_crosscheck_test.cc)
  target_link_libraries(flow_crosscheck_tests PRIVATE autotour_control autotour_synth autotour_test_main
                        autotour_warnings)
  if(TARGET autotour_opencv_flow)
    target_link_libraries(flow_crosscheck_tests PRIVATE autotour_opencv_flow)
    target_compile_definitions(flow_crosscheck_tests PRIVATE AUTOTOUR_HAVE_OPENCV=1)
  else()
    target_compile_definitions(flow_crosscheck_tests PRIVATE AUTOTOUR_HAVE_OPENCV=0)
  endif()
  gtest_discover_tests(flow_crosscheck_tests DISCOVERY_TIMEOUT 60)
endif()
