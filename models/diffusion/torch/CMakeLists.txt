# LibTorch stays inside this target and what links it (training, its tests): the
# engine, the estimators and the roll-outs build and run without it.
add_library(glimpse_diffusion_torch unet_module.cc unet_convolutions.cc heap_reuse.cc
                                   blas_threads.cc training_kernels.cc)
target_link_libraries(glimpse_diffusion_torch PUBLIC glimpse_models ${TORCH_LIBRARIES}
                      PRIVATE ${CMAKE_DL_LIBS})
