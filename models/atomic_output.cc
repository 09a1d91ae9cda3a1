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

// The temporary sibling and the rename need the folder the output goes in.
void RequireParentFolder(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) return;  // the working folder
  std::error_code ec;
  if (!fs::is_directory(parent, ec))
    throw std::runtime_error(path + ": cannot write: the folder " + parent.string() +
                             (fs::exists(parent, ec) ? " is not a folder" : " does not exist"));
}

void RefuseExisting(const std::string& path, bool overwrite, const MayReplace& may_replace) {
  if (!fs::exists(path)) return;
  // Recognising an output reads it: a FIFO or a terminal would block that read forever.
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::is_regular_file(status) && !fs::is_directory(status))
    throw std::runtime_error(path + ": exists and is not a regular file; refusing to replace it");
  if (!overwrite) throw std::runtime_error(path + ": already exists; pass --force to replace it");
  if (!may_replace(path))
    throw std::runtime_error(path + ": exists and is not a glimpse output of this kind; "
                             "refusing to replace it, even with --force");
}

}  // namespace

void CheckFileOutput(const std::string& given, bool overwrite, const MayReplace& may_replace) {
  // "out/" names a folder: writing a file called "out" is not what was asked.
  if (given.empty() || given.back() == '/')
    throw std::runtime_error("'" + given + "': names a folder, not a file");
  const std::string path = Normalised(given);
  RequireParentFolder(path);
  if (fs::is_directory(path))
    throw std::runtime_error(path + ": is a folder; refusing to replace it with a file");
  RefuseExisting(path, overwrite, may_replace);
}

void CheckFolderOutput(const std::string& given, bool overwrite, const MayReplace& may_replace) {
  const std::string dir = Normalised(given);
  RequireParentFolder(dir);
  if (fs::exists(dir) && !fs::is_directory(dir))
    throw std::runtime_error(dir + ": is a file; refusing to replace it with a folder");
  RefuseExisting(dir, overwrite, may_replace);
}

bool FileStartsWith(const std::string& path, std::string_view prefix) {
  std::ifstream in(path, std::ios::binary);
  std::string head(prefix.size(), '\0');
  return in.read(head.data(), static_cast<std::streamsize>(head.size())) && head == prefix;
}

void WriteFileAtomically(const std::string& given, const std::string& contents,
                         bool overwrite, const MayReplace& may_replace) {
  const std::string path = Normalised(given);
  CheckFileOutput(path, overwrite, may_replace);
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
    const std::string why = ec.message();  // before the clean-up reuses ec
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot write: " + why);
  }
}

void WriteFolderAtomically(const std::string& given, bool overwrite, const MayReplace& may_replace,
                           const std::function<void(const std::string&)>& fill) {
  const std::string dir = Normalised(given);
  CheckFolderOutput(dir, overwrite, may_replace);
  const bool exists = fs::exists(dir);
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
