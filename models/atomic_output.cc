#include "models/atomic_output.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace glimpse {
namespace fs = std::filesystem;
namespace {

std::string TemporarySibling(const std::string& path) {
  return path + ".tmp-" + std::to_string(::getpid());
}

}  // namespace

void WriteFileAtomically(const std::string& path, const std::string& contents,
                         bool overwrite) {
  if (!overwrite && fs::exists(path))
    throw std::runtime_error(path + ": already exists; pass --force to replace it");
  const std::string tmp = TemporarySibling(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << contents;
    out.flush();
    if (!out) {
      std::error_code ignored;
      fs::remove(tmp, ignored);
      throw std::runtime_error(path + ": cannot write");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot write: " + ec.message());
  }
}

void WriteFolderAtomically(const std::string& dir, bool overwrite,
                           const std::function<bool(const std::string&)>& may_replace,
                           const std::function<void(const std::string&)>& fill) {
  const bool exists = fs::exists(dir);
  if (exists && !overwrite)
    throw std::runtime_error(dir + ": already exists; pass --force to replace it");
  if (exists && !may_replace(dir))
    throw std::runtime_error(dir + ": exists and is not a glimpse output; refusing to replace it");
  const std::string tmp = TemporarySibling(dir);
  std::error_code ec;
  fs::remove_all(tmp, ec);
  if (!fs::create_directories(tmp, ec) || ec)
    throw std::runtime_error(dir + ": cannot create folder: " + ec.message());
  try {
    fill(tmp);
    if (exists) {
      const std::string old = dir + ".old-" + std::to_string(::getpid());
      fs::rename(dir, old);
      fs::rename(tmp, dir);
      fs::remove_all(old);
    } else {
      fs::rename(tmp, dir);
    }
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
}

}  // namespace glimpse
