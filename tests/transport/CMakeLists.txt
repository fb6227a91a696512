# transport/: gRPC servers and clients over real loopback sockets. The tests that look at the wire messages
# also see the private conversion header (transport/src) and the generated code.
set(TRANSPORT_PRIVATE hcm::transport hcm_transport_proto)
# The real CommandIntake, compiled on its own: hcm::manipulation as a whole pulls in the robot, planning and
# control stack, which these tests do not use.
add_library(transport_test_intake STATIC ${CMAKE_SOURCE_DIR}/manipulation/src/command_intake.cpp)
target_include_directories(transport_test_intake PUBLIC ${CMAKE_SOURCE_DIR}/manipulation/include)
target_link_libraries(transport_test_intake PUBLIC hcm::interface Threads::Threads)
hcm_add_test(convert_test.cpp DEPS ${TRANSPORT_PRIVATE})
target_include_directories(transport_convert_test PRIVATE ${CMAKE_SOURCE_DIR}/transport/src)
hcm_add_test(endpoint_test.cpp DEPS hcm::transport)
hcm_add_test(result_journal_test.cpp DEPS hcm::transport)
hcm_add_test(function_server_test.cpp DEPS ${TRANSPORT_PRIVATE} transport_test_intake)
hcm_add_test(subsystem_server_test.cpp DEPS hcm::transport)
hcm_add_test(tls_test.cpp DEPS hcm::transport)
hcm_add_test(end_to_end_test.cpp DEPS hcm::transport transport_test_intake)

# `hcm serve --role function` (RunServe from apps/src/serve_command.cpp) with a test double behind the intake,
# for the Python example and the `hcm client` test.
find_package(CLI11 REQUIRED)
add_executable(transport_test_server test_server_main.cpp ${CMAKE_SOURCE_DIR}/apps/src/serve_command.cpp)
target_include_directories(transport_test_server PRIVATE ${CMAKE_SOURCE_DIR}/apps/src)
target_link_libraries(transport_test_server PRIVATE hcm::transport transport_test_intake CLI11::CLI11 hcm_warnings)
set_target_properties(transport_test_server PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin/tests)

# Debian's interpreter: python3-grpcio and python3-protobuf are installed for it (not for pyenv shims).
find_program(HCM_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(HCM_SYSTEM_PYTHON)
  add_test(NAME transport_python_upper_app
    COMMAND ${HCM_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_against_server.py
            $<TARGET_FILE:transport_test_server> python-upper-app ${HCM_TRANSPORT_PYTHON_DIR}
            ${CMAKE_SOURCE_DIR}/transport/examples/upper_app.py ${CMAKE_SOURCE_DIR}/datasets/interface/work_command.json)
  set_tests_properties(transport_python_upper_app PROPERTIES LABELS transport TIMEOUT 60
                       PASS_REGULAR_EXPRESSION "PASSED")
  add_test(NAME transport_python_upper_app_tls
    COMMAND ${HCM_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_against_server.py
            $<TARGET_FILE:transport_test_server> python-upper-app-tls ${HCM_TRANSPORT_PYTHON_DIR}
            ${CMAKE_SOURCE_DIR}/transport/examples/upper_app.py ${CMAKE_SOURCE_DIR}/datasets/interface/work_command.json)
  set_tests_properties(transport_python_upper_app_tls PROPERTIES LABELS transport TIMEOUT 60
                       PASS_REGULAR_EXPRESSION "PASSED")
  add_test(NAME transport_hcm_client
    COMMAND ${HCM_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_against_server.py
            $<TARGET_FILE:transport_test_server> hcm-client $<TARGET_FILE:hcm>
            ${CMAKE_SOURCE_DIR}/datasets/interface/work_command.json)
  set_tests_properties(transport_hcm_client PROPERTIES LABELS transport TIMEOUT 60 PASS_REGULAR_EXPRESSION "PASSED")
  # The real thing: `hcm serve` with the simulated cell, every subsystem in its own process; a pick over gRPC.
  add_test(NAME transport_cell_pick_over_grpc
    COMMAND ${HCM_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_against_server.py
            $<TARGET_FILE:hcm> cell-pick ${HCM_TRANSPORT_PYTHON_DIR} ${CMAKE_SOURCE_DIR}/transport/examples/upper_app.py
            ${CMAKE_CURRENT_SOURCE_DIR}/cell_pick_command.json ${CMAKE_SOURCE_DIR}/datasets/cells/default.yaml)
  set_tests_properties(transport_cell_pick_over_grpc PROPERTIES LABELS transport TIMEOUT 600
                       PASS_REGULAR_EXPRESSION "PASSED")
  # Fault injection (issue 24): kill -9 mid-command, hostile sizes, a full disk, 50 clients at once, the CLI.
  # Each asserts exactly one result per received command; together well under 2 minutes on 2 cores.
  foreach(scenario kill9 oversized disk-full disk-full-tmpfs concurrent cli)
    add_test(NAME transport_faults_${scenario}
      COMMAND ${HCM_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/fault_injection.py ${scenario}
              --server $<TARGET_FILE:transport_test_server> --hcm $<TARGET_FILE:hcm>
              --pythonpath ${HCM_TRANSPORT_PYTHON_DIR} --command ${CMAKE_SOURCE_DIR}/datasets/interface/work_command.json)
    set_tests_properties(transport_faults_${scenario} PROPERTIES LABELS "transport;faults" TIMEOUT 120
                         PASS_REGULAR_EXPRESSION "PASSED" SKIP_REGULAR_EXPRESSION "SKIPPED")
  endforeach()
  # The other order: the function first (its subsystems on reserved ports, started after it), its clock
  # 4 minutes ahead of theirs.
  add_test(NAME transport_cell_pick_function_first_clocks_offset
    COMMAND ${HCM_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_against_server.py
            $<TARGET_FILE:hcm> cell-pick-function-first ${CMAKE_CURRENT_SOURCE_DIR}/cell_pick_command.json
            ${CMAKE_SOURCE_DIR}/datasets/cells/default.yaml)
  set_tests_properties(transport_cell_pick_function_first_clocks_offset PROPERTIES LABELS transport TIMEOUT 600
                       PASS_REGULAR_EXPRESSION "PASSED")
  # A work detection behind TLS + token, used by the function through --subsystem-tls-*.
  add_test(NAME transport_cell_remote_subsystem_tls
    COMMAND ${HCM_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_against_server.py
            $<TARGET_FILE:hcm> cell-tls ${CMAKE_CURRENT_SOURCE_DIR}/cell_pick_command.json)
  set_tests_properties(transport_cell_remote_subsystem_tls PROPERTIES LABELS transport TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "PASSED")
endif()

# `hcm serve` refuses a non-loopback listen without TLS and a token (exit 2, the reason on stderr).
add_test(NAME transport_hcm_serve_refuses_plaintext_beyond_loopback
  COMMAND ${CMAKE_COMMAND} -DHCM=$<TARGET_FILE:hcm> "-DARGS=serve;--role;function;--listen;0.0.0.0:50051"
          -DEXPECT_EXIT=2 -P ${CMAKE_SOURCE_DIR}/tests/apps/expect_exit.cmake)
set_tests_properties(transport_hcm_serve_refuses_plaintext_beyond_loopback PROPERTIES LABELS transport
  PASS_REGULAR_EXPRESSION "refusing to listen on 0\\.0\\.0\\.0:50051 without TLS and a bearer token")
