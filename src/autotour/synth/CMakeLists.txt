autotour_module(synth
  SOURCES synthetic_scenes.cc
  DEPS autotour_cloud
  TESTS synthetic_scenes_test.cc)
