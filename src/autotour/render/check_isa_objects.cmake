# Checks the rule of the files compiled with AVX2 / AVX-512 flags (splat_kernels.h) on their
# objects: no weak function (an inline function or template instantiated there: std::min, an Eigen
# expression), since the linker keeps one copy of it for every caller, the baseline code's
# included, which would then run those instructions on older CPUs; and no dynamic initialisation
# (_GLOBAL__sub_I_*), which would run them at the start of every program. Weak data (typeinfo that
# clang's -fsanitize=function emits) holds no instructions and is let through.
# Usage: cmake -DNM=<nm> -DOBJECTS="<object>|<object>|..." -P check_isa_objects.cmake
string(REPLACE "|" ";" objects "${OBJECTS}")
set(checked 0)
set(found "")
foreach(object IN LISTS objects)
  if(NOT object MATCHES "splat_kernel_avx(2|512)\\.cc\\.o(bj)?$")
    continue()
  endif()
  execute_process(COMMAND "${NM}" --defined-only "${object}" OUTPUT_VARIABLE symbols RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${NM} failed on ${object}")
  endif()
  string(REGEX MATCHALL "[^\n]+" lines "${symbols}")
  foreach(line IN LISTS lines)
    if(line MATCHES "^[0-9a-fA-F]* *W " OR line MATCHES "_GLOBAL__sub_I_")
      string(APPEND found "\n  ${object}: ${line}")
    endif()
  endforeach()
  math(EXPR checked "${checked} + 1")
endforeach()
if(NOT checked EQUAL 2)
  message(FATAL_ERROR "expected the objects of splat_kernel_avx2.cc and splat_kernel_avx512.cc, found ${checked}")
endif()
if(found)
  message(FATAL_ERROR "weak functions or static initialisers in the files compiled for AVX2 / AVX-512 "
                      "(see splat_kernels.h); c++filt names them:${found}")
endif()
message(STATUS "splat_kernel_avx2.cc and splat_kernel_avx512.cc define no weak function and no static initialiser")
