// Keeps the memory a LibTorch training step frees inside the process for the next step.
//
// LibTorch's CPU allocator takes every tensor from malloc and returns it when the last
// reference goes. glibc by default serves large blocks with a fresh mmap and unmaps them
// on free (its threshold adapts, but never past 32 MB), and gives the top of the heap
// back to the kernel once more than 128 KB is free there. A training step allocates and
// frees hundreds of MB of activations and gradients, so every step faults all of those
// pages in again. Measured on this project's 2-core machine, cross-attention training
// of the default network ran at 1.8 s a step, nearly all of it in the kernel; with the
// same two thresholds raised, 0.85 to 0.9 s (and BM_TrainingStep in
// benchmarks/diffusion_policy_benchmark.cc measures both heaps).
//
// The cost: the heap keeps its peak size (one step's working set) until the process
// ends. It is process-wide and cannot be undone, which is why training calls it (the
// trainer's Options::keep_freed_memory) rather than every user of LibTorch.
#pragma once

namespace glimpse {

// Raises glibc's mmap and trim thresholds to 1 GiB. Returns false if the C library
// refuses either.
bool KeepFreedMemoryForReuse();

}  // namespace glimpse
