#include "models/diffusion/torch/heap_reuse.h"

#include <gtest/gtest.h>
#include <malloc.h>

#include <cstdlib>

namespace glimpse {
namespace {

// Allocates 64 MB, touches it, and returns how many bytes glibc mapped for it on its own
// (mallinfo2's hblkhd), then frees it. volatile keeps the pair from being elided.
size_t BytesMappedForABigBlock() {
  constexpr size_t kBytes = size_t{64} << 20;
  const size_t before = mallinfo2().hblkhd;
  auto* volatile block = static_cast<char*>(std::malloc(kBytes));
  block[0] = 1;
  block[kBytes - 1] = 1;
  const size_t mapped = mallinfo2().hblkhd - before;
  std::free(block);
  return mapped;
}

// With glibc's defaults a 64 MB block is mapped alone (the mmap threshold never adapts
// past 32 MB) and unmapped on free, so the next step maps and faults it in again. Other
// tests in this executable train, so the defaults may be gone already: this checks the
// state after the call only.
TEST(HeapReuse, ABigFreedBlockStaysInTheHeapForTheNextStep) {
  ASSERT_TRUE(KeepFreedMemoryForReuse());
  EXPECT_EQ(BytesMappedForABigBlock(), 0u);
  // Freed, it stays in the heap (not trimmed) for the next allocation.
  EXPECT_GE(mallinfo2().fordblks, size_t{64} << 20);
  EXPECT_EQ(BytesMappedForABigBlock(), 0u);
}

}  // namespace
}  // namespace glimpse
