# The core: libraries, optimizers, models, planners, costs, buffers, sessions. No HTTP here.
file(GLOB_RECURSE SINDYRL_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SINDYRL_CORE_SOURCES EXCLUDE REGEX ".*/common/codec/.*")
add_library(sindyrl_core STATIC ${SINDYRL_CORE_SOURCES})
target_include_directories(sindyrl_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# SLEEF (libsleef-dev): the vector atan2, sin/cos, sqrt, hypot, log of the rollout kernel.
pkg_check_modules(SLEEF REQUIRED IMPORTED_TARGET sleef>=3.5)
target_link_libraries(sindyrl_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE PkgConfig::SLEEF)

# Kernels compiled once per instruction set and chosen at run time (nn/kernel_isa.cpp); the rest
# of the core stays baseline x86-64. The NN layer kernel: no FMA contraction, so every path gives
# the same bits. The rollout kernel: FMA where the ISA has it, written out (Fma()), nothing
# contracted behind its back.
set(SINDYRL_NN_KERNELS nn/dense_kernel_baseline.cpp nn/dense_kernel_avx2.cpp
  nn/dense_kernel_avx512.cpp)
set(SINDYRL_ROLLOUT_KERNELS planner/rollout_kernel_baseline.cpp planner/rollout_kernel_avx2.cpp
  planner/rollout_kernel_avx512.cpp)
set_property(SOURCE ${SINDYRL_NN_KERNELS} ${SINDYRL_ROLLOUT_KERNELS} APPEND PROPERTY
  COMPILE_OPTIONS -ffp-contract=off)
# The slot buffers are read as double and as vectors of double; -O3 unrolls the loops over a
# register block's vectors, so its accumulators live in registers.
set_property(SOURCE ${SINDYRL_ROLLOUT_KERNELS} APPEND PROPERTY COMPILE_OPTIONS
  -fno-strict-aliasing -O3)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$"
   AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_property(SOURCE nn/dense_kernel_avx2.cpp APPEND PROPERTY COMPILE_OPTIONS -mavx2)
  set_property(SOURCE nn/dense_kernel_avx512.cpp APPEND PROPERTY COMPILE_OPTIONS -mavx512f)
  set_property(SOURCE planner/rollout_kernel_avx2.cpp APPEND PROPERTY COMPILE_OPTIONS -mavx2
    -mfma)
  set_property(SOURCE planner/rollout_kernel_avx512.cpp APPEND PROPERTY COMPILE_OPTIONS
    -mavx512f)
  target_compile_definitions(sindyrl_core PRIVATE SINDYRL_X86_KERNELS=1)
endif()

# The JSON of the core's options that both the daemon and the client write (codec/): the
# readers with the field's path in every message, and the planner's options. JSON, no HTTP.
file(GLOB SINDYRL_CODEC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/codec/*.cpp)
add_library(sindyrl_codec STATIC ${SINDYRL_CODEC_SOURCES})
target_link_libraries(sindyrl_codec PUBLIC sindyrl_core nlohmann_json::nlohmann_json)
