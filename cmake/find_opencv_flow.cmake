# OpenCV's dense optical flow (Farnebäck) for the test that checks the controller's flow
# independently (src/autotour/control/flow_crosscheck_test.cc). Test-only: the library and the
# tool never link it. Debian's split packages libopencv-{core,imgproc,video}-dev ship the headers
# and libraries but no CMake or pkg-config file (those come with the whole libopencv-dev, ~100
# packages), so the config package is tried first and the three libraries are found by hand
# otherwise. Defines the INTERFACE target autotour_opencv_flow when everything is there, and
# warns (the test is then skipped loudly) when not.
if(TARGET autotour_opencv_flow)
  return()
endif()
if(NOT AUTOTOUR_WITH_OPENCV)
  message(STATUS "OpenCV not looked for (AUTOTOUR_WITH_OPENCV=OFF): flow_crosscheck_tests skip")
  return()
endif()
find_package(OpenCV QUIET COMPONENTS core imgproc video)
if(OpenCV_FOUND)
  add_library(autotour_opencv_flow INTERFACE)
  target_include_directories(autotour_opencv_flow SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(autotour_opencv_flow INTERFACE ${OpenCV_LIBS})
  message(STATUS "OpenCV ${OpenCV_VERSION} (test-only, Farnebäck flow check): config package")
  return()
endif()
find_path(AUTOTOUR_OPENCV_INCLUDE_DIR opencv2/video/tracking.hpp PATH_SUFFIXES opencv4)
find_library(AUTOTOUR_OPENCV_CORE_LIB opencv_core)
find_library(AUTOTOUR_OPENCV_IMGPROC_LIB opencv_imgproc)
find_library(AUTOTOUR_OPENCV_VIDEO_LIB opencv_video)
if(AUTOTOUR_OPENCV_INCLUDE_DIR AND AUTOTOUR_OPENCV_CORE_LIB AND AUTOTOUR_OPENCV_IMGPROC_LIB
   AND AUTOTOUR_OPENCV_VIDEO_LIB)
  add_library(autotour_opencv_flow INTERFACE)
  target_include_directories(autotour_opencv_flow SYSTEM INTERFACE ${AUTOTOUR_OPENCV_INCLUDE_DIR})
  target_link_libraries(autotour_opencv_flow INTERFACE ${AUTOTOUR_OPENCV_VIDEO_LIB}
                        ${AUTOTOUR_OPENCV_IMGPROC_LIB} ${AUTOTOUR_OPENCV_CORE_LIB})
  message(STATUS "OpenCV (test-only, Farnebäck flow check): ${AUTOTOUR_OPENCV_VIDEO_LIB}")
else()
  message(WARNING "OpenCV core/imgproc/video not found: the Farnebäck flow check "
                  "(flow_crosscheck_tests) will be SKIPPED. scripts/install_deps.sh installs "
                  "libopencv-video-dev libopencv-imgproc-dev libopencv-core-dev.")
endif()
