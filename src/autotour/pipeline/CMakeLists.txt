# pipeline: a scan opened for views and tours (LOD cache policy), the scene the explorer explores,
# one view probed, and a whole tour (or its resumption) as one call: what the command line and the
# Python module call.
autotour_module(pipeline
  SOURCES open_scan.cc copc_octree.cc loaded_scene.cc run_tour.cc scene_up.cc export_tour.cc
  DEPS autotour_tour autotour_control autotour_io nlohmann_json::nlohmann_json
  TESTS pipeline_test.cc copc_octree_test.cc
  TEST_DEPS autotour_synth)
