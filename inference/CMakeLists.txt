# inference: random streams, the simulator, the likelihood engine.
add_library(glimpse_inference
  demonstrations.cc
  evaluation.cc
  policy_rollout.cc
  frechet_distance.cc
  profile_likelihood.cc
  simulator.cc
  smoothed_likelihood.cc
  step_cache.cc
  trajectory_likelihood.cc
)
target_include_directories(glimpse_inference PUBLIC ${PROJECT_SOURCE_DIR} ${RANDOM123_INCLUDE_DIR})
target_link_libraries(glimpse_inference PUBLIC glimpse_models OpenMP::OpenMP_CXX)
