#include "models/diffusion/torch/training_kernels.h"

#include <dlfcn.h>

#include <ATen/Version.h>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "models/diffusion/packed_gemm.h"  // CpuHasAvx2Fma

namespace glimpse {
namespace {

// oneDNN's C API (dnnl.h; the enum values are those of dnnl_cpu_isa_t), found among
// the libraries LibTorch loaded, so a build without oneDNN's headers links unchanged.
constexpr int kDnnlSuccess = 0;
constexpr unsigned kDnnlIsaAvx2 = 0x7;

struct OneDnn {
  int (*set_max_isa)(unsigned) = nullptr;
  unsigned (*effective_isa)() = nullptr;
};

const OneDnn& FindOneDnn() {
  static const OneDnn found = [] {
    OneDnn d;
    d.set_max_isa =
        reinterpret_cast<int (*)(unsigned)>(dlsym(RTLD_DEFAULT, "dnnl_set_max_cpu_isa"));
    d.effective_isa =
        reinterpret_cast<unsigned (*)()>(dlsym(RTLD_DEFAULT, "dnnl_get_effective_cpu_isa"));
    if (!d.set_max_isa || !d.effective_isa) d = {};
    return d;
  }();
  return found;
}

std::string OneDnnIsa() {
  if (!FindOneDnn().effective_isa) return "none";
  const unsigned isa = FindOneDnn().effective_isa();
  switch (isa) {
    case 0x1: return "sse41";
    case 0x3: return "avx";
    case 0x7: return "avx2";
  }
  char hex[32];
  std::snprintf(hex, sizeof hex, "wider than avx2 (0x%x)", isa);
  return hex;
}

// ATen does not export its capability query; show_config() prints it
// ("CPU capability usage: AVX2", "NO AVX" for DEFAULT) and fixes it as the first
// dispatch would.
std::string AtenCapability() {
  const std::string config = at::show_config();
  const std::string key = "CPU capability usage: ";
  const size_t at = config.find(key);
  if (at == std::string::npos) return "unknown";
  std::string name;
  for (size_t i = at + key.size(); i < config.size() && !std::isspace(config[i]); ++i)
    name += static_cast<char>(std::tolower(static_cast<unsigned char>(config[i])));
  return name == "no" ? "default" : name;  // DEFAULT prints as "NO AVX"
}

std::string OpenBlasCore() {
  auto corename = reinterpret_cast<char* (*)()>(dlsym(RTLD_DEFAULT, "openblas_get_corename"));
  return corename ? corename() : "none";
}

}  // namespace

TrainingKernels TrainingKernelsFromName(const std::string& name, const std::string& what) {
  if (name == "native") return TrainingKernels::kNative;
  if (name == "avx2") return TrainingKernels::kAvx2;
  throw std::invalid_argument(what + " is '" + name + "'; must be native or avx2");
}

void UseTrainingKernels(TrainingKernels kernels) {
  if (kernels == TrainingKernels::kNative) return;
  // oneDNN refuses a new cap once it has generated code; a cap it already has is fine.
  if (FindOneDnn().set_max_isa && FindOneDnn().set_max_isa(kDnnlIsaAvx2) != kDnnlSuccess &&
      (FindOneDnn().effective_isa() & ~kDnnlIsaAvx2) != 0)
    throw std::logic_error(
        "training kernels: oneDNN already chose kernels wider than AVX2 in this process; the "
        "AVX2 cap must come before the first LibTorch operator");
  // ATen trusts this variable without asking the CPU: never name AVX2 to one without it.
  // A cap never widens: a user's "default" (or "avx2") stays as it is.
  const char* asked = std::getenv("ATEN_CPU_CAPABILITY");
  const bool within_cap =
      asked && (std::string(asked) == "default" || std::string(asked) == "avx2");
  if (internal::CpuHasAvx2Fma() && !within_cap)
    setenv("ATEN_CPU_CAPABILITY", "avx2", /*overwrite=*/1);
  if (AtenCapability() == "avx512")
    throw std::logic_error(
        "training kernels: ATen already runs AVX-512 kernels in this process; the AVX2 cap "
        "must come before the first LibTorch operator");
}

std::string DescribeTrainingKernels() {
  return nlohmann::json{{"aten", AtenCapability()},
                        {"onednn", OneDnnIsa()},
                        {"openblas", OpenBlasCore()}}
      .dump();
}

}  // namespace glimpse
