# The core: libraries, optimizers, models, planners, costs, buffers, sessions. No HTTP here.
file(GLOB_RECURSE SINDYRL_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sindyrl_core STATIC ${SINDYRL_CORE_SOURCES})
target_include_directories(sindyrl_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sindyrl_core PUBLIC Eigen3::Eigen Threads::Threads)
