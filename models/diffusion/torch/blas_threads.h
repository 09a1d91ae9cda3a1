// The size of OpenBLAS's own thread pool, for the BLAS calls inside LibTorch's operators.
//
// LibTorch runs its operators on its OpenMP threads (torch::set_num_threads) and hands
// the matrix products it does not give oneDNN to the system BLAS, which after
// scripts/setup.sh is OpenBLAS's pthread build (the top-level CMakeLists.txt keeps
// Debian's Ceres target from linking ATLAS's BLAS in front of it). OpenBLAS starts a
// pool of a thread per core and keeps it spinning on sched_yield between calls, so at
// two LibTorch threads on two cores the two pools take turns on the same cores. On
// this project's 2-core AVX2 machine (2026-12-18) a batch-256 training step of the
// default network took 710 and 775 ms with OpenBLAS's pool and 543 ms twice with one
// BLAS thread (BM_TrainingStep, medians of 3); 150 steps of train-policy 116 to 127 s
// against 86 to 88 s. At one LibTorch thread the pool made no difference (889 against
// 878 ms). A profile of the two-thread step had a third of its samples in libgomp's
// and the kernel's scheduling code.
//
// The pool's size changes the rounding of a large product: a 600 x 700 x 500 sgemm on
// 2 threads and on 1 differs in 65% of its entries, by at most 5e-5 (each is 7e-5 from
// the double-precision product). OpenBLAS's default pool is one thread per core, so a
// fixed count also keeps a training's bits from depending on the machine's core count.
//
// Looked up at run time (dlsym), so a process whose libblas.so.3 is another BLAS links
// and runs unchanged: the calls then report that there is no OpenBLAS. They see
// whether OpenBLAS is loaded, not which library serves sgemm_ (that is the build's
// business: test/examples/cli_linkage_test.cc).
#pragma once

namespace glimpse {

// OpenBLAS's current thread count, or 0 when no OpenBLAS is loaded in this process.
int OpenBlasThreads();

// Sets OpenBLAS's thread count (threads >= 1; the library caps it at its build's
// maximum) and returns the count it now has; 0, changing nothing, without OpenBLAS.
int SetOpenBlasThreads(int threads);

}  // namespace glimpse
