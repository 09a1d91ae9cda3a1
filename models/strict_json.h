// Parsing the JSON a user may have edited by hand (meta.json, estimate files, a model
// file's header), strictly.
//
// nlohmann::json takes a NUL byte as the end of its input and ignores what follows,
// and keeps the last of two equal keys in an object: a meta.json with "r_obs" twice in
// its truth would silently mean the second. Both are refused here.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace glimpse {

// The JSON value in `text`. Throws std::invalid_argument with a one-line reason (the
// parser's own, "a NUL byte in the text", or "key 'K' appears twice in one object")
// for the caller to prefix with the file's name.
nlohmann::json ParseStrictJson(const std::string& text);

}  // namespace glimpse
