// Writing user-visible outputs without ever leaving them half-written.
//
// Files and folders are written under a temporary sibling name and renamed into place
// once complete; rename within one file system is atomic. An existing target is
// replaced only when the caller says so (--force) and when `may_replace` recognises it
// as a glimpse output of the kind about to be written: --force never replaces a user's
// own file or folder that happens to sit at the path.
#pragma once

#include <functional>
#include <string>
#include <string_view>

namespace glimpse {

// Whether an existing output at a path is ours to replace.
using MayReplace = std::function<bool(const std::string&)>;

// What WriteFileAtomically would refuse, checked now: throws std::runtime_error naming
// the path if the folder it goes in does not exist, if it names a folder, or if it
// exists and either !overwrite or !may_replace(path). Commands call it before long
// work, so that a refusal never comes after the work.
void CheckFileOutput(const std::string& path, bool overwrite, const MayReplace& may_replace);

// The same for WriteFolderAtomically: the folder it goes in must exist, and an existing
// `dir` is replaced only when overwrite is set and may_replace(dir) says it is ours.
void CheckFolderOutput(const std::string& dir, bool overwrite, const MayReplace& may_replace);

// Writes `contents` to `path` atomically, after CheckFileOutput. Throws
// std::runtime_error naming the path on any I/O failure.
void WriteFileAtomically(const std::string& path, const std::string& contents,
                         bool overwrite, const MayReplace& may_replace);

// Whether the file at `path` begins with `prefix` (false when it cannot be read): the
// usual MayReplace of a format with magic bytes.
bool FileStartsWith(const std::string& path, std::string_view prefix);

// Calls fill(tmp_dir) on a fresh temporary folder beside `dir`, then renames it to
// `dir`, after CheckFolderOutput. On any exception the temporary folder is removed and
// an existing `dir` is left as it was.
void WriteFolderAtomically(const std::string& dir, bool overwrite, const MayReplace& may_replace,
                           const std::function<void(const std::string&)>& fill);

}  // namespace glimpse
