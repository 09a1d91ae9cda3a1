// Deterministic parallel loops: work is split over indices, every index writes only its
// own slot, and reductions happen afterwards in index order. Thread count never changes
// a result.
#pragma once

#include <omp.h>

#include <exception>
#include <limits>
#include <mutex>

namespace glimpse::internal {

inline int ResolveThreads(int threads) {
  return threads > 0 ? threads : omp_get_max_threads();
}

// Calls body(i) for i in [0, n) on `threads` threads (0: all). If bodies throw, the
// exception of the lowest index is rethrown once all have finished, so the error a
// user sees does not depend on scheduling either.
template <typename Body>
void ParallelFor(size_t n, int threads, Body&& body) {
  const int t = ResolveThreads(threads);
  std::exception_ptr error;
  size_t error_index = std::numeric_limits<size_t>::max();
  std::mutex mutex;
#pragma omp parallel for schedule(dynamic, 4) num_threads(t) if (t > 1 && n > 1)
  for (long i = 0; i < static_cast<long>(n); ++i) {
    try {
      body(static_cast<size_t>(i));
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      if (static_cast<size_t>(i) < error_index) {
        error_index = static_cast<size_t>(i);
        error = std::current_exception();
      }
    }
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace glimpse::internal
