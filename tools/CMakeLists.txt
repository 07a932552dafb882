# make_sample_scene: writes the project's sample scene (data/sample/room.ply) from synth.
add_executable(make_sample_scene make_sample_scene.cc)
target_link_libraries(make_sample_scene PRIVATE autotour_synth autotour_io autotour_warnings)
