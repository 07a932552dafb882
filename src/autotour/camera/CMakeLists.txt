# camera: intrinsics, SE(3), the 5-DOF pose and its robot Jacobian (to be filled in).
autotour_module(camera
  SOURCES camera_placeholder.cc
  DEPS autotour_core)
