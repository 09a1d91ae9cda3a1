# estimators: CEM (and more), behind one interface.
add_library(glimpse_estimators
  bayesian_optimization.cc
  bayesian_optimization_proposal.cc
  expected_improvement.cc
  trust_region.cc
  bootstrap.cc
  ceres_refinement.cc
  chained_estimator.cc
  cross_entropy_method.cc
  estimator.cc
  estimator_factory.cc
  gaussian_process.cc
  observation_fit.cc
  profile_estimator.cc
  full_profile.cc
  level_crossing.cc
  local_curvature.cc
  uncertainty.cc
)
target_include_directories(glimpse_estimators PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(glimpse_estimators PUBLIC glimpse_inference PRIVATE Ceres::ceres Boost::headers)

# Behaviour cloning of the diffusion policy: the estimators' only LibTorch target.
add_library(glimpse_policy_training diffusion_policy_trainer.cc)
target_include_directories(glimpse_policy_training PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(glimpse_policy_training PUBLIC glimpse_inference glimpse_diffusion_torch)
