autotour_module(render
  SOURCES frame.cc splat_renderer.cc post_passes.cc lod_traversal.cc
  DEPS autotour_camera autotour_cloud
  TESTS splat_renderer_test.cc post_passes_test.cc lod_traversal_test.cc
  TEST_DEPS autotour_io)
