# The daemon, a folder per concept (docs/design.md). The HTTP layer (server/http/) is our own
# on POSIX sockets; httplib is only the client's, the tests' and the benchmarks' library.
# Includes point down: main → app/ (router, request gate, the handler) → api, events, ui, auth,
# metrics, ... → http/ (the transport), which includes no other folder of server/.
file(GLOB_RECURSE SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SERVER_SOURCES EXCLUDE REGEX ".*/server/main\\.cpp$")
add_library(sindyrld_lib STATIC ${SERVER_SOURCES})
include(${CMAKE_CURRENT_SOURCE_DIR}/ui/ui_assets.cmake)
sindyrl_add_ui_assets(sindyrld_lib)
target_include_directories(sindyrld_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sindyrld_lib PUBLIC sindyrl_core sindyrl_codec nlohmann_json::nlohmann_json
  spdlog::spdlog CLI11::CLI11 Threads::Threads simdjson::simdjson)
target_compile_definitions(sindyrld_lib PUBLIC SINDYRL_VERSION="${SINDYRL_VERSION}")
add_executable(sindyrld ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
target_link_libraries(sindyrld PRIVATE sindyrld_lib)
