# Benchmarks (Google Benchmark): built with the tree, run by scripts/bench.sh, never by ctest.
add_library(sindyrl_bench_problems STATIC bench_problems.cpp)
target_include_directories(sindyrl_bench_problems PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sindyrl_bench_problems PUBLIC sindyrl_core)

add_executable(sindyrl_bench bench_core.cpp)
target_link_libraries(sindyrl_bench PRIVATE sindyrl_bench_problems benchmark::benchmark
  nlohmann_json::nlohmann_json)

# The dyna policies: acting, the trainers' throughput and time to a return (against
# bench/peers/torch_policy.py).
add_executable(sindyrl_bench_policy bench_policy.cpp)
target_link_libraries(sindyrl_bench_policy PRIVATE sindyrl_bench_problems benchmark::benchmark
  nlohmann_json::nlohmann_json)

# Against a real daemon on loopback; only bench_transport.cpp includes httplib.h.
if(TARGET sindyrld AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_http.cpp)
  add_executable(sindyrl_bench_http bench_http.cpp bench_transport.cpp)
  # sindyrld_lib for ParseSessionConfig: the in-process comparison uses the same JSON.
  target_link_libraries(sindyrl_bench_http PRIVATE sindyrl_bench_problems sindyrld_lib
    nlohmann_json::nlohmann_json PkgConfig::HTTPLIB Threads::Threads)
  target_compile_definitions(sindyrl_bench_http PRIVATE SINDYRLD_PATH="$<TARGET_FILE:sindyrld>")
  add_dependencies(sindyrl_bench_http sindyrld)
endif()

# Start-up time of a daemon on a large --data-dir (writes the directory through the daemon's
# persistence code, then times the load). Run by hand; see docs/operations.md.
if(TARGET sindyrld_lib)
  add_executable(sindyrl_bench_startup bench_startup.cpp)
  target_link_libraries(sindyrl_bench_startup PRIVATE sindyrld_lib)
endif()

# The mechanical systems' refits, the mass-matrix form beside explicit degree 3: the client's
# simulators for the data, the daemon's parser for the sessions' configurations.
if(TARGET sindyrl_client_lib AND TARGET sindyrld_lib)
  add_executable(sindyrl_bench_fit bench_fit.cpp)
  target_link_libraries(sindyrl_bench_fit PRIVATE sindyrl_client_lib sindyrld_lib
    benchmark::benchmark nlohmann_json::nlohmann_json)
endif()
