# The pinhole kernels (splat_kernels.h): the scalar one at the build's baseline ISA; on x86-64 also
# the AVX2 and AVX-512 ones, each compiled with its own ISA flags whatever AUTOTOUR_ARCH and chosen
# at run time by the CPU (splat_kernels.cc). Those two files follow the rule stated in
# splat_kernels.h (intrinsics and internal functions only), or baseline code could end up running
# their instructions.
set(_render_kernels splat_kernel_scalar.cc)
if(AUTOTOUR_X86_64)
  list(APPEND _render_kernels splat_kernel_avx2.cc splat_kernel_avx512.cc)
  set_source_files_properties(splat_kernel_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  # GCC 12 warns falsely from its own avx512fintrin.h (GCC bug 105593, fixed in 13), and with
  # -fsanitize=address also -Wuninitialized ("__m512d __Y = __Y"); these options come after the
  # target's -Wall.
  set(_gcc_before_13 "$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>")
  # Tuned for AMD Zen (scheduling only: the instructions stay AVX-512F/VL). With GCC 12's generic
  # or Intel tunings the kernel splats the render_bench view 14 % slower on the project's machine
  # (AMD EPYC, Zen 5: 17.75 ms against 15.58; znver1, 2 and 3 alike; bench/RESULTS.md), where the
  # old -march=native build tuned for znver3. A native build keeps its own tuning.
  set(_avx512_options -mavx512f -mavx512vl -mavx2 -mfma $<${_gcc_before_13}:-Wno-maybe-uninitialized>
      $<${_gcc_before_13}:-Wno-uninitialized>)
  if(NOT AUTOTOUR_NATIVE)
    list(APPEND _avx512_options -mtune=znver3)
  endif()
  set_source_files_properties(splat_kernel_avx512.cc PROPERTIES COMPILE_OPTIONS "${_avx512_options}")
endif()

autotour_module(render
  SOURCES frame.cc splat_renderer.cc ${_render_kernels} splat_kernels.cc splat_equirect.cc post_passes.cc
          lod_traversal.cc
  DEPS autotour_camera autotour_cloud
  TESTS splat_renderer_test.cc post_passes_test.cc lod_traversal_test.cc
  TEST_DEPS autotour_io)
if(AUTOTOUR_X86_64)
  target_compile_definitions(autotour_render PRIVATE AUTOTOUR_X86_KERNELS=1)
endif()
if(AUTOTOUR_X86_64 AND AUTOTOUR_BUILD_TESTS)
  add_test(NAME SplatKernels.IsaFilesDefineNoWeakFunctions
           COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} "-DOBJECTS=$<JOIN:$<TARGET_OBJECTS:autotour_render>,|>"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_isa_objects.cmake)
endif()
