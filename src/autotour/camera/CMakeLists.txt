# camera: intrinsics, SE(3), the 5-DOF pose and its robot Jacobian (paper Sec. 2.2, Eq. 9-10, 21).
autotour_module(camera
  SOURCES intrinsics.cc se3.cc pose5.cc
  DEPS autotour_core
  TESTS intrinsics_test.cc se3_test.cc pose5_test.cc)
