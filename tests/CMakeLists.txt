# Unit tests of the core (no HTTP) and of the daemon's parts, the client's own tests, and
# integration tests that start the real daemon (and client) binaries on loopback.
file(GLOB UNIT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp)
add_executable(unit_tests ${UNIT_SOURCES})
target_link_libraries(unit_tests PRIVATE sindyrl_core Catch2::Catch2WithMain nlohmann_json::nlohmann_json)
target_compile_definitions(unit_tests PRIVATE
  SINDYRL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/reference")
catch_discover_tests(unit_tests TEST_PREFIX "unit/")

# Unit tests of the daemon's parts (server/): no binary started, sockets only where the part
# is the connection server.
file(GLOB SERVER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/server/*.cpp)
if(SERVER_TEST_SOURCES AND TARGET sindyrld_lib)
  add_executable(server_tests ${SERVER_TEST_SOURCES})
  target_link_libraries(server_tests PRIVATE sindyrld_lib Catch2::Catch2WithMain)
  target_compile_definitions(server_tests PRIVATE SINDYRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  catch_discover_tests(server_tests TEST_PREFIX "server/")
endif()

file(GLOB CLIENT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/client/*.cpp)
if(CLIENT_TEST_SOURCES AND TARGET sindyrl_client_lib AND TARGET sindyrld)
  add_executable(client_tests ${CLIENT_TEST_SOURCES})
  target_link_libraries(client_tests PRIVATE sindyrl_client_lib Catch2::Catch2WithMain)
  target_compile_definitions(client_tests PRIVATE
    SINDYRL_CLIENT_PATH="$<TARGET_FILE:sindyrl>"
    SINDYRLD_PATH="$<TARGET_FILE:sindyrld>")
  add_dependencies(client_tests sindyrl sindyrld)
  catch_discover_tests(client_tests TEST_PREFIX "client/")
endif()

# The crash-point test's child: the daemon's store, registry and router without sockets, which
# kills itself at a chosen file operation (tests/integration/test_crash_points.cpp).
if(TARGET sindyrld_lib)
  add_executable(store_crash_child ${CMAKE_CURRENT_SOURCE_DIR}/server/crash_child/crash_child.cpp)
  target_link_libraries(store_crash_child PRIVATE sindyrld_lib)
endif()

file(GLOB INTEGRATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/integration/*.cpp)
if(INTEGRATION_SOURCES AND TARGET sindyrld AND TARGET store_crash_child)
  add_executable(integration_tests ${INTEGRATION_SOURCES})
  target_link_libraries(integration_tests PRIVATE Catch2::Catch2WithMain
    nlohmann_json::nlohmann_json PkgConfig::HTTPLIB Threads::Threads)
  target_compile_definitions(integration_tests PRIVATE
    SINDYRLD_PATH="$<TARGET_FILE:sindyrld>"
    SINDYRL_CRASH_CHILD_PATH="$<TARGET_FILE:store_crash_child>"
    SINDYRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(integration_tests sindyrld store_crash_child)
  catch_discover_tests(integration_tests TEST_PREFIX "integration/")
endif()

# The fuzz corpus and its findings through the fuzz harness (the fuzzer itself: scripts/fuzz.sh).
add_subdirectory(fuzz)

# The STLSQ fixtures must be what tests/reference/make_fixtures.py writes (it exits 77, a skip,
# when the interpreter has no NumPy; Debian's /usr/bin/python3 has python3-numpy).
if(EXISTS /usr/bin/python3)
  set(SINDYRL_REFERENCE_PYTHON /usr/bin/python3)
else()
  find_program(SINDYRL_REFERENCE_PYTHON python3)
endif()
if(SINDYRL_REFERENCE_PYTHON)
  add_test(NAME "reference/fixtures match make_fixtures.py"
    COMMAND ${SINDYRL_REFERENCE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/reference/make_fixtures.py --check)
  set_tests_properties("reference/fixtures match make_fixtures.py" PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 60)
else()
  message(STATUS "no python3: the fixture drift check is not registered")
endif()

# Source rules: no function over 100 lines in common/, server/, client/ (the kernel exempt),
# with a self-test of the checker on synthetic sources.
if(SINDYRL_REFERENCE_PYTHON)
  add_test(NAME "source/no function over 100 lines"
    COMMAND ${SINDYRL_REFERENCE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/source/test_long_functions.py)
  set_tests_properties("source/no function over 100 lines" PROPERTIES TIMEOUT 60)
endif()

# `sindyrl simulate` against an independent implementation of the benchmark environments
# (docs/environments.md restates their definition).
if(SINDYRL_REFERENCE_PYTHON AND TARGET sindyrl)
  add_test(NAME "reference/simulate matches an independent implementation of the spec"
    COMMAND ${SINDYRL_REFERENCE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/reference/benchmarks_reference.py
            --check $<TARGET_FILE:sindyrl>)
  set_tests_properties("reference/simulate matches an independent implementation of the spec"
    PROPERTIES TIMEOUT 120)
endif()

# The deployment of docker/: real nginx (nginx-light) with docker/nginx.conf in front of three
# daemons started by docker/entrypoint.sh, on loopback (tests/deploy/deploy_test.py). The
# paper part
# takes one to a few minutes (label slow).
if(SINDYRL_REFERENCE_PYTHON AND TARGET sindyrl AND TARGET sindyrld)
  set(SINDYRL_DEPLOY_TEST ${SINDYRL_REFERENCE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/deploy/deploy_test.py)
  set(SINDYRL_DEPLOY_ARGS --sindyrld $<TARGET_FILE:sindyrld> --sindyrl $<TARGET_FILE:sindyrl>
    --source-dir ${PROJECT_SOURCE_DIR})
  add_test(NAME "deploy/nginx routes each session to its node and isolates a dead node"
    COMMAND ${SINDYRL_DEPLOY_TEST} routing ${SINDYRL_DEPLOY_ARGS})
  set_tests_properties("deploy/nginx routes each session to its node and isolates a dead node"
    PROPERTIES TIMEOUT 120 LABELS deploy)
  add_test(NAME "deploy/a node restarted on its data dir serves its sessions again"
    COMMAND ${SINDYRL_DEPLOY_TEST} restart ${SINDYRL_DEPLOY_ARGS})
  set_tests_properties("deploy/a node restarted on its data dir serves its sessions again"
    PROPERTIES TIMEOUT 120 LABELS deploy)
  add_test(NAME "deploy/nginx passes Authorization through to the nodes"
    COMMAND ${SINDYRL_DEPLOY_TEST} auth ${SINDYRL_DEPLOY_ARGS})
  set_tests_properties("deploy/nginx passes Authorization through to the nodes"
    PROPERTIES TIMEOUT 120 LABELS deploy)
  add_test(NAME "deploy/raw HTTP cases through nginx get exactly their answers and run nothing hidden"
    COMMAND ${SINDYRL_DEPLOY_TEST} conformance ${SINDYRL_DEPLOY_ARGS})
  set_tests_properties("deploy/raw HTTP cases through nginx get exactly their answers and run nothing hidden"
    PROPERTIES TIMEOUT 120 LABELS deploy)
  add_test(NAME "deploy/paper --seeds 2 through nginx gives the numbers of one daemon"
    COMMAND ${SINDYRL_DEPLOY_TEST} paper --seeds 2 ${SINDYRL_DEPLOY_ARGS})
  set_tests_properties("deploy/paper --seeds 2 through nginx gives the numbers of one daemon"
    PROPERTIES TIMEOUT 600 LABELS "deploy;slow")
endif()

# The Python client (client/python): unittest against real daemons, once with NumPy and once
# with it hidden (the list code path), the offline install into a fresh venv (python3-venv),
# and the pendulum example (it must swing up).
if(SINDYRL_REFERENCE_PYTHON AND TARGET sindyrld)
  set(SINDYRL_PY_DIR ${PROJECT_SOURCE_DIR}/client/python)
  set(SINDYRL_PY_RUN ${SINDYRL_REFERENCE_PYTHON} ${SINDYRL_PY_DIR}/tests/run.py)
  set(SINDYRL_PY_FAST test_model test_session test_errors test_daemon)
  add_test(NAME "python/client with NumPy" COMMAND ${SINDYRL_PY_RUN} --numpy ${SINDYRL_PY_FAST})
  add_test(NAME "python/client without NumPy"
    COMMAND ${SINDYRL_PY_RUN} --no-numpy ${SINDYRL_PY_FAST})
  add_test(NAME "python/offline install in a fresh venv" COMMAND ${SINDYRL_PY_RUN} test_install)
  add_test(NAME "python/pendulum example swings up" COMMAND ${SINDYRL_PY_RUN} test_example)
  set_tests_properties("python/client with NumPy" "python/client without NumPy"
    "python/offline install in a fresh venv" "python/pendulum example swings up" PROPERTIES
    ENVIRONMENT "SINDYRLD=$<TARGET_FILE:sindyrld>;PYTHONDONTWRITEBYTECODE=1"
    TIMEOUT 300 LABELS python)
  # Two venvs and two pip builds: ~20 s alone, over 2 minutes beside a parallel build.
  set_tests_properties("python/offline install in a fresh venv" PROPERTIES TIMEOUT 900)
endif()

# The dashboard (server/ui): its scripts' logic under node's test runner, and the page in a
# real browser, Debian's headless Chromium driven over the DevTools pipe, against a real
# daemon (tests/browser/test_dashboard.py, ~5 s). Neither is skipped when its tool is missing:
# scripts/install-deps.sh installs both, and CI must run them.
find_program(SINDYRL_NODE node)
if(SINDYRL_NODE)
  add_test(NAME "ui/page scripts: SSE parser and what the page computes (node --test)"
    COMMAND ${SINDYRL_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/ui/test_sse.mjs
            ${CMAKE_CURRENT_SOURCE_DIR}/ui/test_format.mjs)
else()
  add_test(NAME "ui/page scripts: SSE parser and what the page computes (node --test)"
    COMMAND sh -c "echo 'node is not installed: run scripts/install-deps.sh' >&2; exit 1")
endif()
set_tests_properties("ui/page scripts: SSE parser and what the page computes (node --test)"
  PROPERTIES TIMEOUT 60 LABELS ui)
if(SINDYRL_REFERENCE_PYTHON AND TARGET sindyrld)
  add_test(NAME "browser/the dashboard in headless Chromium against a daemon with tokens"
    COMMAND ${SINDYRL_REFERENCE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/browser/test_dashboard.py
            test --sindyrld $<TARGET_FILE:sindyrld>)
  set_tests_properties("browser/the dashboard in headless Chromium against a daemon with tokens"
    PROPERTIES TIMEOUT 120 LABELS "browser;ui" ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endif()
