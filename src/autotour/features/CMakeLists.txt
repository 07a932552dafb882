# features: photometric entropy and its derivatives (paper Eq. 1-2, 7-12), obstacle cost (Eq. 3, 14).
autotour_module(features
  SOURCES bspline.cc entropy_model.cc entropy.cc max_filter.cc image_gradient.cc obstacle.cc
          obstacle_octree.cc coverage.cc floor_map.cc
  DEPS autotour_render autotour_camera autotour_cloud
  TESTS entropy_test.cc image_gradient_test.cc obstacle_test.cc coverage_test.cc floor_map_test.cc
  TEST_DEPS autotour_io autotour_synth)
