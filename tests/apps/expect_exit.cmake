# Runs ${HCM} ${ARGS}, prints its stdout and stderr, and fails unless it exited with ${EXPECT_EXIT}.
execute_process(COMMAND ${HCM} ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("${out}${err}")
if(NOT rc EQUAL EXPECT_EXIT)
  message(FATAL_ERROR "exit code ${rc}, expected ${EXPECT_EXIT}")
endif()
