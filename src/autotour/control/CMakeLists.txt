# control: the hierarchical control step (paper Eq. 17-24) and the explorer (Sec. 3.4).
autotour_module(control
  SOURCES controller.cc explorer.cc
  DEPS autotour_features autotour_render autotour_camera autotour_cloud
  TESTS controller_test.cc explorer_test.cc
  TEST_DEPS autotour_io autotour_synth)
