autotour_module(core
  SOURCES error.cc file_arena.cc logging.cc mapped_file.cc memory.cc
  DEPS Eigen3::Eigen fmt::fmt spdlog::spdlog Threads::Threads
  TESTS error_test.cc file_arena_test.cc memory_test.cc random_test.cc)
