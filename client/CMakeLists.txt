# The reference client: simulators, the closed-loop runner, the study's experiments.
# Only client/http*.cpp include httplib.h.
file(GLOB CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER CLIENT_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
# The study's experiments, report and figures (`sindyrl paper`).
file(GLOB CLIENT_PAPER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/paper/*.cpp)
list(APPEND CLIENT_SOURCES ${CLIENT_PAPER_SOURCES})
# The benchmark environments, a file each (client/envs/).
file(GLOB CLIENT_ENV_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/envs/*.cpp)
list(APPEND CLIENT_SOURCES ${CLIENT_ENV_SOURCES})
if(CLIENT_SOURCES)
  add_library(sindyrl_client_lib STATIC ${CLIENT_SOURCES})
  target_include_directories(sindyrl_client_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(sindyrl_client_lib PUBLIC sindyrl_core sindyrl_codec nlohmann_json::nlohmann_json
    PkgConfig::HTTPLIB CLI11::CLI11 Threads::Threads)
  target_compile_definitions(sindyrl_client_lib PUBLIC SINDYRL_VERSION="${SINDYRL_VERSION}")
  add_executable(sindyrl ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  target_link_libraries(sindyrl PRIVATE sindyrl_client_lib)
  # The embedded default starts this daemon when no --server is given.
  if(TARGET sindyrld)
    add_dependencies(sindyrl sindyrld)
  endif()
endif()
