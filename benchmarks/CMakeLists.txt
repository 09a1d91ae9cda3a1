# Google Benchmark programs; see each file's header for what it measures.
add_executable(engine_benchmark engine_benchmark.cc)
target_link_libraries(engine_benchmark PRIVATE glimpse_estimators benchmark::benchmark)
add_executable(bayesian_optimization_benchmark bayesian_optimization_benchmark.cc)
target_link_libraries(bayesian_optimization_benchmark PRIVATE glimpse_estimators benchmark::benchmark)

# Every estimator on every paper scenario: a Markdown table and SVG convergence plots.
add_executable(estimator_benchmark estimator_benchmark.cc)
target_link_libraries(estimator_benchmark PRIVATE glimpse_estimators CLI11::CLI11)

# The diffusion policy: one control decision per sampler, a forward pass, a training step.
add_executable(diffusion_policy_benchmark diffusion_policy_benchmark.cc)
target_link_libraries(diffusion_policy_benchmark PRIVATE glimpse_policy_training benchmark::benchmark)

# The Fréchet mean of a reference planned like the learned policy with errors of a given
# size, and a trained model's per-decision error against it (a Markdown table).
add_executable(imitation_error_budget imitation_error_budget.cc)
target_link_libraries(imitation_error_budget PRIVATE glimpse_inference CLI11::CLI11)

# How often the 95% intervals cover the truth over seeded datasets (a Markdown table).
add_executable(interval_coverage interval_coverage.cc)
target_link_libraries(interval_coverage PRIVATE glimpse_estimators CLI11::CLI11)
