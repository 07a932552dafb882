autotour_module(cloud
  SOURCES point_cloud.cc spacing.cc local_spacing.cc spatial_grid.cc octree.cc octree_cache.cc
          up_axis.cc
  DEPS autotour_core
  TESTS cell_hash_test.cc spacing_test.cc local_spacing_test.cc spatial_grid_test.cc octree_test.cc
        octree_cache_test.cc up_axis_test.cc
  TEST_DEPS autotour_synth)
