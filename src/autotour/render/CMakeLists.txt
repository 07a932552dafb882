autotour_module(render
  SOURCES splat_renderer.cc
  DEPS autotour_camera autotour_cloud
  TESTS splat_renderer_test.cc post_passes_test.cc
  TEST_DEPS autotour_io)
