# The daemon, a folder per concept (docs/design.md). Only server/http/ includes httplib.h (its
# <resolv.h> defines a macro `_res` that breaks Eigen; docs/design.md, "Dependencies").
file(GLOB_RECURSE SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SERVER_SOURCES EXCLUDE REGEX ".*/server/main\\.cpp$")
add_library(sindyrld_lib STATIC ${SERVER_SOURCES})
target_include_directories(sindyrld_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sindyrld_lib PUBLIC sindyrl_core nlohmann_json::nlohmann_json
  spdlog::spdlog PkgConfig::HTTPLIB CLI11::CLI11)
target_compile_definitions(sindyrld_lib PUBLIC SINDYRL_VERSION="${SINDYRL_VERSION}")
add_executable(sindyrld ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
target_link_libraries(sindyrld PRIVATE sindyrld_lib)
