# The fuzz harnesses: harness.cpp over the API, http_harness.cpp over the raw HTTP parser. With
# SINDYRL_FUZZ (clang, see scripts/fuzz.sh): the libFuzzer targets fuzz_api and fuzz_http, built
# from the server's sources without the sockets (http_server, connection) and main. In every
# other build: fuzz_replay and fuzz_http_replay, ctests that run each seed corpus and its
# recorded findings through the same harness.
if(SINDYRL_FUZZ)
  file(GLOB_RECURSE FUZZ_SERVER_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/server/*.cpp)
  list(FILTER FUZZ_SERVER_SOURCES EXCLUDE REGEX
    ".*/server/(main\\.cpp|http/(http_server|connection)\\.cpp)$")
  add_library(sindyrl_fuzz_server STATIC ${FUZZ_SERVER_SOURCES})
  include(${PROJECT_SOURCE_DIR}/server/ui/ui_assets.cmake)
  sindyrl_add_ui_assets(sindyrl_fuzz_server)
  target_include_directories(sindyrl_fuzz_server PUBLIC ${PROJECT_SOURCE_DIR}/server)
  target_link_libraries(sindyrl_fuzz_server PUBLIC sindyrl_core sindyrl_codec nlohmann_json::nlohmann_json
    spdlog::spdlog simdjson::simdjson)
  target_compile_definitions(sindyrl_fuzz_server PUBLIC SINDYRL_VERSION="${SINDYRL_VERSION}")
  add_library(sindyrl_fuzz_harness STATIC harness.cpp)
  target_link_libraries(sindyrl_fuzz_harness PUBLIC sindyrl_fuzz_server)
  add_executable(fuzz_api fuzz_api.cpp)
  target_link_libraries(fuzz_api PRIVATE sindyrl_fuzz_harness)
  target_link_options(fuzz_api PRIVATE -fsanitize=fuzzer)
  add_executable(fuzz_http fuzz_http.cpp http_harness.cpp)
  target_link_libraries(fuzz_http PRIVATE sindyrl_fuzz_server)
  target_link_options(fuzz_http PRIVATE -fsanitize=fuzzer)
  # The replay drivers under the same sanitizers, to run a finding without libFuzzer.
  add_executable(fuzz_replay replay.cpp)
  target_link_libraries(fuzz_replay PRIVATE sindyrl_fuzz_harness)
  add_executable(fuzz_http_replay replay.cpp http_harness.cpp)
  target_compile_definitions(fuzz_http_replay PRIVATE SINDYRL_REPLAY_HTTP)
  target_link_libraries(fuzz_http_replay PRIVATE sindyrl_fuzz_server)
elseif(TARGET sindyrld_lib)
  add_executable(fuzz_replay replay.cpp harness.cpp)
  target_link_libraries(fuzz_replay PRIVATE sindyrld_lib)
  add_test(NAME "fuzz/the seed corpus and every recorded finding replay without a finding"
    COMMAND fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus ${CMAKE_CURRENT_SOURCE_DIR}/regressions)
  set_tests_properties("fuzz/the seed corpus and every recorded finding replay without a finding"
    PROPERTIES TIMEOUT 120)
  add_executable(fuzz_http_replay replay.cpp http_harness.cpp)
  target_compile_definitions(fuzz_http_replay PRIVATE SINDYRL_REPLAY_HTTP)
  target_link_libraries(fuzz_http_replay PRIVATE sindyrld_lib)
  add_test(NAME "fuzz/the HTTP parser's seed corpus and findings replay without a finding"
    COMMAND fuzz_http_replay ${CMAKE_CURRENT_SOURCE_DIR}/http_corpus
            ${CMAKE_CURRENT_SOURCE_DIR}/http_regressions)
  set_tests_properties("fuzz/the HTTP parser's seed corpus and findings replay without a finding"
    PROPERTIES TIMEOUT 120)
endif()
