# The command line (build/glimpse) and the examples: thin layers over the libraries.
add_executable(glimpse
  cli/main.cc
  cli/cli_common.cc
  cli/demo_command.cc
  cli/estimate_command.cc
  cli/evaluate_command.cc
  cli/simulate_command.cc
  cli/rollout_command.cc
  cli/train_policy_command.cc
)
target_link_libraries(glimpse PRIVATE glimpse_estimators glimpse_policy_training CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(glimpse PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

add_executable(custom_observation_model custom_observation_model.cc)
target_link_libraries(custom_observation_model PRIVATE glimpse_estimators)

add_executable(compare_estimators compare_estimators.cc)
target_link_libraries(compare_estimators PRIVATE glimpse_estimators)
