// Writing user-visible outputs without ever leaving them half-written.
//
// Files and folders are written under a temporary sibling name and renamed into place
// once complete; rename within one file system is atomic. An existing target is
// replaced only when the caller says so.
#pragma once

#include <functional>
#include <string>

namespace glimpse {

// Throws std::runtime_error naming the path if it exists and !overwrite. Commands call
// it before long work, so that a refusal to replace an output never comes after it.
void RefuseExistingOutput(const std::string& path, bool overwrite);

// Writes `contents` to `path` atomically. Throws std::runtime_error naming the path if
// it exists and !overwrite, or on any I/O failure.
void WriteFileAtomically(const std::string& path, const std::string& contents,
                         bool overwrite);

// Calls fill(tmp_dir) on a fresh temporary folder beside `dir`, then renames it to
// `dir`. If `dir` exists it is replaced only when overwrite is set and
// may_replace(dir) says it is ours. On any exception the temporary folder is removed.
void WriteFolderAtomically(const std::string& dir, bool overwrite,
                           const std::function<bool(const std::string&)>& may_replace,
                           const std::function<void(const std::string&)>& fill);

}  // namespace glimpse
