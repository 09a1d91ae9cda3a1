// Text for one-line error messages: numbers as a person would write them, and input
// text made safe to quote.
//
// A user's file can hold anything, and its bytes end up in our messages: a newline in a
// field splits the one-line error in two, a NUL cuts it short where C strings end, and
// a 100 KB cell becomes a 100 KB line. std::to_string(double) prints %f: -1e308 as 309
// digits, 1e-9 as "0.000000".
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace glimpse {

// %.10g: "1.7", "-1e+308", "1e-09".
std::string ShownNumber(double value);

// `text` with control bytes escaped (\n, \r, \t, \0, other as \xNN) and, past
// max_chars, cut to max_chars followed by "... (N bytes)". Other bytes, UTF-8
// included, are kept as they are.
std::string Printable(std::string_view text, size_t max_chars = 80);

}  // namespace glimpse
