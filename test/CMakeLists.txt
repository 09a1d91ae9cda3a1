# One test executable from every *_test.cc under test/, mirroring the library layout
# (test/models/x_test.cc tests models/x.h).
file(GLOB_RECURSE GLIMPSE_TEST_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
# Tests of the LibTorch targets build into their own executable (test/torch/).
list(FILTER GLIMPSE_TEST_SOURCES EXCLUDE REGEX "_torch_test\\.cc$")

add_executable(glimpse_tests ${GLIMPSE_TEST_SOURCES})
target_include_directories(glimpse_tests PRIVATE ${PROJECT_SOURCE_DIR})
# gmock for the matchers (HasSubstr) that check error messages.
target_link_libraries(glimpse_tests PRIVATE glimpse_estimators GTest::gmock GTest::gtest_main
                      nlohmann_json::nlohmann_json)
# End-to-end tests (test/examples/) run the command line binary.
add_dependencies(glimpse_tests glimpse)
target_compile_definitions(glimpse_tests PRIVATE GLIMPSE_CLI="$<TARGET_FILE:glimpse>")

include(GoogleTest)
gtest_discover_tests(glimpse_tests DISCOVERY_TIMEOUT 60)

# The custom-observation-model recipe, end to end: exits non-zero if the estimate of
# the user's model is off by more than 1%.
add_test(NAME examples.custom_observation_model COMMAND custom_observation_model 40)
# The examples' one argument: a one-line error for anything but a positive integer,
# and exit 2 (PASS_REGULAR_EXPRESSION alone would ignore the exit status, so the shell
# prints it for the expression to match).
foreach(example custom_observation_model compare_estimators)
  add_test(NAME examples.${example}.bad_argument
           COMMAND sh -c "\"$0\" $1 2>&1; echo \"exit status $?\"" $<TARGET_FILE:${example}>
                   $<IF:$<STREQUAL:${example},compare_estimators>,0,abc>)
  set_tests_properties(examples.${example}.bad_argument PROPERTIES PASS_REGULAR_EXPRESSION
                       "error: trajectories '[^']*' is not a positive integer\nexit status 2")
endforeach()

# The LibTorch side: the training network against the Eigen forward pass, and the
# trainer (loss, reproduction of demonstrations, resume).
file(GLOB GLIMPSE_TORCH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/torch/*_torch_test.cc)
add_executable(glimpse_torch_tests ${GLIMPSE_TORCH_TEST_SOURCES})
target_include_directories(glimpse_torch_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(glimpse_torch_tests PRIVATE glimpse_policy_training GTest::gmock GTest::gtest_main)
gtest_discover_tests(glimpse_torch_tests DISCOVERY_TIMEOUT 60)
