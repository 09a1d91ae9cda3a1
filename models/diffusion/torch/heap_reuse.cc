#include "models/diffusion/torch/heap_reuse.h"

#include <malloc.h>

namespace glimpse {

bool KeepFreedMemoryForReuse() {
  // mallopt takes an int; 1 GiB is far above any single tensor of the default network
  // at batch 256 and well inside the range glibc accepts.
  constexpr int kThreshold = 1 << 30;
  return mallopt(M_MMAP_THRESHOLD, kThreshold) == 1 && mallopt(M_TRIM_THRESHOLD, kThreshold) == 1;
}

}  // namespace glimpse
