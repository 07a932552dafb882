autotour_module(cloud
  SOURCES point_cloud.cc spacing.cc
  DEPS autotour_core
  TESTS spacing_test.cc)
