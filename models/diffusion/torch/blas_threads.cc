#include "models/diffusion/torch/blas_threads.h"

#include <dlfcn.h>

#include <stdexcept>
#include <string>

namespace glimpse {
namespace {

// OpenBLAS's own entry points (cblas.h), found among the libraries already loaded.
struct OpenBlas {
  void (*set)(int) = nullptr;
  int (*get)() = nullptr;
};

const OpenBlas& Find() {
  static const OpenBlas found = [] {
    OpenBlas b;
    b.set = reinterpret_cast<void (*)(int)>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
    b.get = reinterpret_cast<int (*)()>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
    if (!b.set || !b.get) b = {};
    return b;
  }();
  return found;
}

}  // namespace

int OpenBlasThreads() { return Find().get ? Find().get() : 0; }

int SetOpenBlasThreads(int threads) {
  if (threads < 1)
    throw std::invalid_argument("OpenBLAS threads must be at least 1, got " +
                                std::to_string(threads));
  if (!Find().set) return 0;
  Find().set(threads);
  return Find().get();
}

}  // namespace glimpse
