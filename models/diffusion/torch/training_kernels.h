// Which vector kernels a training run's arithmetic runs on, and a cap that makes an
// AVX-512 machine run the AVX2 machines' kernels.
//
// Three libraries under LibTorch pick their kernels by the CPU: ATen's vectorised
// operators (DEFAULT, AVX2 or AVX-512), oneDNN's JIT convolutions (up to AVX-512), and
// OpenBLAS's sgemm (a core type chosen when the library loads: Haswell, Zen,
// SkylakeX, ...). Their sums round differently, so the same seed on two machines can
// train two models that part in the fourth digit of the loss within a few hundred
// steps and end as two different policies. Measured on a Zen 5 machine (AVX-512) with
// the README's best recipe: oneDNN's own choice there (avx512_core_bf16) ended at
// validation 0.018915 and 3.28 on seed 1000's layouts; capped at AVX2 it ended at
// 0.018953, the Zen 2 and Zen 3 machines' model (roll-outs equal to the printed
// digits), whose figure there is 2.91. Debian's ATen ran AVX2 kernels on that machine
// either way; OpenBLAS's Haswell and Zen cores gave the same bits, SkylakeX's others.
//
// kAvx2 caps ATen and oneDNN at AVX2 before their first use. OpenBLAS cannot be told
// after it has loaded: the environment variable OPENBLAS_CORETYPE=Haswell chooses its
// core at start-up, and DescribeTrainingKernels() reports the one it has.
#pragma once

#include <string>

namespace glimpse {

enum class TrainingKernels {
  kNative,  // whatever each library picks for this CPU (fastest)
  kAvx2,    // ATen and oneDNN at most AVX2 (the same bits on AVX2 and AVX-512 CPUs)
};

// "native" or "avx2"; throws std::invalid_argument naming `what` for anything else.
TrainingKernels TrainingKernelsFromName(const std::string& name, const std::string& what);

// Applies the cap to this process. Must run before its first LibTorch operator: once
// ATen or oneDNN has chosen wider kernels, throws std::logic_error. kNative changes
// nothing. On a CPU without AVX2 and FMA, kAvx2 leaves ATen's DEFAULT kernels, and
// ATEN_CPU_CAPABILITY=default set by the user stays (the cap never widens).
void UseTrainingKernels(TrainingKernels kernels);

// The kernels this process runs on, as one JSON object:
// {"aten": "avx2", "onednn": "avx2", "openblas": "Haswell"}. ATen's is
// "default", "avx2" or "avx512"; oneDNN's the widest instruction set it may use
// ("sse41", "avx", "avx2", "wider than avx2 (0x..)" with oneDNN's dnnl_cpu_isa_t
// value, or "none" when it is not loaded); OpenBLAS's its core name ("none" without
// OpenBLAS). Asking fixes ATen's and oneDNN's choices.
std::string DescribeTrainingKernels();

}  // namespace glimpse
