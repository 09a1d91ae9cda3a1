# models: world, dynamics, observation spaces, detection, policies, data formats.
add_library(glimpse_models
  action_noise.cc
  atomic_output.cc
  attractor_repulsor_policy.cc
  cone_observation_space.cc
  observation_space_check.cc
  csv_reader.cc
  error_text.cc
  strict_json.cc
  dataset_io.cc
  obstacle.cc
  observation_model.cc
  scenario.cc
  unicycle.cc
  agent_model.cc
  diffusion/packed_gemm.cc
  diffusion/packed_gemm_half.cc
  diffusion/unet_forward.cc
  diffusion/unet_layers.cc
  diffusion/action_normalizer.cc
  diffusion/diffusion_model_file.cc
  diffusion/diffusion_policy.cc
  diffusion/noise_schedule.cc
  diffusion/observation_encoder.cc
  diffusion/unet_config.cc
)
target_include_directories(glimpse_models PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(glimpse_models PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
# Jets only (header-only use of Ceres in the smoothed cone).
target_include_directories(glimpse_models PRIVATE ${CERES_INCLUDE_DIRS})

# The half-precision weights' kernel, for CPUs with AVX2, FMA and F16C only: packed_gemm.cc
# calls it after checking, and the file defines nothing else (packed_gemm_kernel.h).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(diffusion/packed_gemm_half.cc PROPERTIES
    COMPILE_OPTIONS "-mavx2;-mfma;-mf16c")
endif()

# The diffusion policy's training network: the only part of models/ that links LibTorch.
add_subdirectory(diffusion/torch)
