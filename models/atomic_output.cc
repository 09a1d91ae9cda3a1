#include "models/atomic_output.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace glimpse {
namespace fs = std::filesystem;
namespace {

// "out/ds/" and "out/ds" name the same folder; the siblings must sit beside it.
std::string Normalised(const std::string& path) {
  fs::path p = fs::path(path).lexically_normal();
  if (p.has_parent_path() && p.filename().empty()) p = p.parent_path();
  return p.string();
}

std::string TemporarySibling(const std::string& path) {
  return path + ".tmp-" + std::to_string(::getpid());
}

}  // namespace

void RefuseExistingOutput(const std::string& given, bool overwrite) {
  const std::string path = Normalised(given);
  if (!overwrite && fs::exists(path))
    throw std::runtime_error(path + ": already exists; pass --force to replace it");
}

void WriteFileAtomically(const std::string& given, const std::string& contents,
                         bool overwrite) {
  const std::string path = Normalised(given);
  RefuseExistingOutput(path, overwrite);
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

void WriteFolderAtomically(const std::string& given, bool overwrite,
                           const std::function<bool(const std::string&)>& may_replace,
                           const std::function<void(const std::string&)>& fill) {
  const std::string dir = Normalised(given);
  RefuseExistingOutput(dir, overwrite);
  const bool exists = fs::exists(dir);
  if (exists && !may_replace(dir))
    throw std::runtime_error(dir + ": exists and is not a glimpse output; refusing to replace it");
  const std::string tmp = TemporarySibling(dir);
  std::error_code ec;
  fs::remove_all(tmp, ec);
  if (!fs::create_directories(tmp, ec) || ec)
    throw std::runtime_error(dir + ": cannot create folder: " + ec.message());
  const std::string old = dir + ".old-" + std::to_string(::getpid());
  bool moved_old = false;
  try {
    fill(tmp);
    if (exists) {
      fs::rename(dir, old);
      moved_old = true;
      fs::rename(tmp, dir);
      fs::remove_all(old);
    } else {
      fs::rename(tmp, dir);
    }
  } catch (const std::exception& e) {
    fs::remove_all(tmp, ec);
    if (moved_old && !fs::exists(dir)) fs::rename(old, dir, ec);  // put the user's data back
    if (dynamic_cast<const fs::filesystem_error*>(&e))
      throw std::runtime_error(dir + ": cannot write: " + e.what());
    throw;
  }
}

}  // namespace glimpse
