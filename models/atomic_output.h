// Writing user-visible outputs without ever leaving them half-written.
//
// Files and folders are written under a temporary sibling name and renamed into place
// once complete; rename within one file system is atomic. An existing target is
// replaced only when the caller says so.
#pragma once

#include <functional>
#include <string>

namespace glimpse {

// What WriteFileAtomically would refuse, checked now: throws std::runtime_error naming
// the path if the folder it goes in does not exist, if it names a folder, or if it
// exists and !overwrite. Commands call it before long work, so that a refusal never
// comes after the work.
void CheckFileOutput(const std::string& path, bool overwrite);

// The same for WriteFolderAtomically: the folder it goes in must exist, and an existing
// `dir` is replaced only when overwrite is set and may_replace(dir) says it is ours.
void CheckFolderOutput(const std::string& dir, bool overwrite,
                       const std::function<bool(const std::string&)>& may_replace);

// Writes `contents` to `path` atomically, after CheckFileOutput. Throws
// std::runtime_error naming the path on any I/O failure.
void WriteFileAtomically(const std::string& path, const std::string& contents,
                         bool overwrite);

// Calls fill(tmp_dir) on a fresh temporary folder beside `dir`, then renames it to
// `dir`, after CheckFolderOutput. On any exception the temporary folder is removed and
// an existing `dir` is left as it was.
void WriteFolderAtomically(const std::string& dir, bool overwrite,
                           const std::function<bool(const std::string&)>& may_replace,
                           const std::function<void(const std::string&)>& fill);

}  // namespace glimpse
