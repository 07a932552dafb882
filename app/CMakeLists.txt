add_executable(autotour main.cc info_command.cc)
target_include_directories(autotour PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(autotour PRIVATE autotour_io CLI11::CLI11 nlohmann_json::nlohmann_json
                      autotour_warnings)
set_target_properties(autotour PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
