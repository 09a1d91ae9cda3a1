#include "models/error_text.h"

#include <cstdio>

namespace glimpse {

std::string ShownNumber(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", value);
  return buffer;
}

std::string Printable(std::string_view text, size_t max_chars) {
  std::string out;
  const std::string_view shown = text.substr(0, max_chars);
  for (const char c : shown) {
    const auto byte = static_cast<unsigned char>(c);
    switch (c) {
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      case '\0': out += "\\0"; break;
      default:
        if (byte < 0x20 || byte == 0x7f) {
          char hex[8];
          std::snprintf(hex, sizeof hex, "\\x%02x", byte);
          out += hex;
        } else {
          out += c;
        }
    }
  }
  if (shown.size() < text.size())
    out.append("... (").append(std::to_string(text.size())).append(" bytes)");
  return out;
}

}  // namespace glimpse
