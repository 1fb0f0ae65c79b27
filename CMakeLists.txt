cmake_minimum_required(VERSION 3.22)
project(sindyrl VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  # Numerical code and planners are unusable at -O0; tests run the optimised build too.
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(SINDYRL_BUILD_TESTS "Build the test suite" ON)
option(SINDYRL_BUILD_BENCH "Build the benchmarks" ON)
option(SINDYRL_WERROR "Treat warnings as errors" OFF)
# A clang build of only the core, the server's parsers and the libFuzzer target (tests/fuzz,
# scripts/fuzz.sh): every file instrumented for coverage and checked by ASan and UBSan.
option(SINDYRL_FUZZ "Build only the API fuzz target (clang, libFuzzer)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
if(SINDYRL_WERROR)
  add_compile_options(-Werror)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(spdlog 1.10 REQUIRED)
find_package(CLI11 REQUIRED)
# The hot request bodies (server/codec/fast_transitions.cpp).
find_package(simdjson 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib>=0.11)

set(SINDYRL_VERSION ${PROJECT_VERSION})

if(SINDYRL_FUZZ)
  # Asserts on (Eigen's and libstdc++'s bounds checks find more); -O1 keeps the build short,
  # and so does leaving out UBSan's vptr, alignment and object-size checks (they made the
  # Eigen-heavy files compile 1.6 times as long).
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O1 -g")
  add_compile_options(-fsanitize=address,undefined,fuzzer-no-link
    -fno-sanitize=vptr,alignment,object-size -fno-sanitize-recover=all -fno-omit-frame-pointer
    -D_GLIBCXX_ASSERTIONS)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(common)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(common)
add_subdirectory(server)
add_subdirectory(client)

if(SINDYRL_BUILD_TESTS)
  enable_testing()
  find_package(Catch2 2 REQUIRED)
  include(Catch)
  add_subdirectory(tests)
endif()

if(SINDYRL_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()
