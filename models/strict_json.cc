#include "models/strict_json.h"

#include <set>
#include <stdexcept>
#include <vector>

#include "models/error_text.h"

namespace glimpse {

nlohmann::json ParseStrictJson(const std::string& text) {
  if (text.find('\0') != std::string::npos)
    throw std::invalid_argument("a NUL byte in the text");
  // The keys seen so far in each object being parsed, innermost last.
  std::vector<std::set<std::string>> keys;
  std::string repeated;
  const nlohmann::json::parser_callback_t check = [&](int, nlohmann::json::parse_event_t event,
                                                      nlohmann::json& parsed) {
    using Event = nlohmann::json::parse_event_t;
    if (event == Event::object_start) keys.emplace_back();
    if (event == Event::object_end && !keys.empty()) keys.pop_back();
    if (event == Event::key && !keys.empty() && repeated.empty() &&
        !keys.back().insert(parsed.get<std::string>()).second)
      repeated = parsed.get<std::string>();
    return true;
  };
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text, check);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(e.what());
  }
  if (!repeated.empty())
    throw std::invalid_argument("key '" + Printable(repeated) + "' appears twice in one object");
  return j;
}

}  // namespace glimpse
