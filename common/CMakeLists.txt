# The core: libraries, optimizers, models, planners, costs, buffers, sessions. No HTTP here.
file(GLOB_RECURSE SINDYRL_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sindyrl_core STATIC ${SINDYRL_CORE_SOURCES})
target_include_directories(sindyrl_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sindyrl_core PUBLIC Eigen3::Eigen Threads::Threads)

# The NN layer kernel once per instruction set, chosen at run time (nn/kernel_isa.cpp); the
# rest of the core stays baseline x86-64. No FMA contraction, so every path gives the same bits.
set(SINDYRL_NN_KERNELS nn/dense_kernel_baseline.cpp nn/dense_kernel_avx2.cpp
  nn/dense_kernel_avx512.cpp)
set_property(SOURCE ${SINDYRL_NN_KERNELS} APPEND PROPERTY COMPILE_OPTIONS -ffp-contract=off)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$"
   AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_property(SOURCE nn/dense_kernel_avx2.cpp APPEND PROPERTY COMPILE_OPTIONS -mavx2)
  set_property(SOURCE nn/dense_kernel_avx512.cpp APPEND PROPERTY COMPILE_OPTIONS -mavx512f)
  target_compile_definitions(sindyrl_core PRIVATE SINDYRL_X86_KERNELS=1)
endif()
