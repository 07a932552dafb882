# `cmake --install build --prefix P`: the tool (P/bin/autotour), the static libraries (P/lib), the
# public headers (P/include/autotour/...) and the CMake package (P/lib/cmake/autotour), so that an
# outside project does
#   find_package(autotour CONFIG REQUIRED)
#   target_link_libraries(x PRIVATE autotour::autotour)
# (examples/cpp; tests/install_test.sh builds it against an installed tree). The Python module,
# when built, installs itself into P/lib/pythonX.Y/site-packages/autotour (python/CMakeLists.txt).
#
# The public headers are those the umbrella header src/autotour/autotour.h includes, directly or
# through other project headers: that closure is computed here from the #include lines, so a
# header that no public header needs (a reader's internals, a test helper) is not installed, and a
# public header can never include one that is missing from the install.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

configure_file(${PROJECT_SOURCE_DIR}/cmake/version.h.in ${PROJECT_BINARY_DIR}/include/autotour/version.h @ONLY)

function(autotour_header_closure ROOT OUT)
  set(todo ${ROOT})
  set(seen "")
  while(todo)
    list(POP_FRONT todo header)
    if(header IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${header})
    set(file ${PROJECT_SOURCE_DIR}/src/${header})
    if(NOT EXISTS ${file})
      continue()  # generated (autotour/version.h)
    endif()
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
    file(STRINGS ${file} lines REGEX "^#include \"autotour/")
    foreach(line IN LISTS lines)
      string(REGEX REPLACE "^#include \"([^\"]+)\".*" "\\1" included "${line}")
      list(APPEND todo ${included})
    endforeach()
  endwhile()
  set(${OUT} ${seen} PARENT_SCOPE)
endfunction()

autotour_header_closure(autotour/autotour.h AUTOTOUR_PUBLIC_HEADERS)
foreach(header IN LISTS AUTOTOUR_PUBLIC_HEADERS)
  get_filename_component(dir ${header} DIRECTORY)
  if(EXISTS ${PROJECT_SOURCE_DIR}/src/${header})
    install(FILES ${PROJECT_SOURCE_DIR}/src/${header} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/${dir})
  endif()
endforeach()
install(FILES ${PROJECT_BINARY_DIR}/include/autotour/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/autotour)

# autotour::autotour: every library (the pipeline links the layers below it).
add_library(autotour_all INTERFACE)
add_library(autotour::autotour ALIAS autotour_all)
set_target_properties(autotour_all PROPERTIES EXPORT_NAME autotour)
target_link_libraries(autotour_all INTERFACE autotour_pipeline)

# The instruction set the libraries were compiled for is also the consumers': Eigen's fixed-size
# types are aligned to the widest vector the compiler may use (16 bytes with SSE, 32 with AVX,
# 64 with AVX-512), so a struct holding one (Rigid3, Matrix6d, ...) has another layout in code
# compiled for another instruction set, and passing it between the two corrupts it silently.
if(AUTOTOUR_ARCH_FLAGS)
  target_compile_options(autotour_core INTERFACE $<INSTALL_INTERFACE:${AUTOTOUR_ARCH_FLAGS}>)
endif()

get_property(libraries GLOBAL PROPERTY AUTOTOUR_LIBRARIES)
list(REMOVE_ITEM libraries autotour_synth)  # the synthetic test scenes: not part of the product
install(TARGETS ${libraries} autotour_all autotour_warnings EXPORT autotourTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS autotour RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT autotourTargets NAMESPACE autotour:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/autotour)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/autotourConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/autotourConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/autotour)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/autotourConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/autotourConfig.cmake ${PROJECT_BINARY_DIR}/autotourConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/autotour)
