#include "models/csv_reader.h"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "models/dataset_io.h"
#include "models/error_text.h"

namespace glimpse::internal {
namespace {

std::vector<std::string_view> Split(std::string_view line) {
  std::vector<std::string_view> out;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    out.push_back(line.substr(start, comma == std::string_view::npos ? comma : comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace

// Appended rather than "'" + std::string(field): GCC 12 warns (-Wrestrict, a false
// positive) on the insert at offset 0 that operator+(const char*, string&&) inlines.
std::string Quoted(std::string_view field) {
  return std::string("'").append(Printable(field)).append("'");
}

CsvReader::CsvReader(const std::string& path, std::vector<std::string> columns)
    : path_(path), columns_(std::move(columns)) {
  if (std::filesystem::is_directory(path))
    throw DatasetError(path + ": is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DatasetError(path + ": cannot open file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  data_ = buffer.str();
  // Spreadsheets save CSV with a UTF-8 byte-order mark; pandas reads past it too.
  if (data_.starts_with("\xEF\xBB\xBF")) data_.erase(0, 3);
  const size_t end = data_.find('\n');
  std::string_view header(data_.data(), end == std::string::npos ? data_.size() : end);
  if (!header.empty() && header.back() == '\r') header.remove_suffix(1);
  std::string expected;
  for (const std::string& c : columns_) expected += (expected.empty() ? "" : ",") + c;
  if (header != expected)
    throw DatasetError(path + ":1: header is " + Quoted(header) + "; expected '" + expected +
                       "'");
  pos_ = end == std::string::npos ? data_.size() : end + 1;
}

bool CsvReader::Next() {
  while (pos_ < data_.size()) {
    const size_t end = data_.find('\n', pos_);
    if (end == std::string::npos) {
      ++line_;
      FailRow("truncated file: last line has no newline");
    }
    std::string_view line(data_.data() + pos_, end - pos_);
    pos_ = end + 1;
    ++line_;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) continue;
    fields_ = Split(line);
    if (fields_.size() != columns_.size())
      FailRow("has " + std::to_string(fields_.size()) + " fields; expected " +
              std::to_string(columns_.size()));
    return true;
  }
  return false;
}

double CsvReader::Number(size_t i) const {
  const std::string_view f = fields_[i];
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), value);
  if (ec != std::errc() || ptr != f.data() + f.size() || f.empty())
    Fail(i, Quoted(f) + " is not a number");
  if (!std::isfinite(value)) Fail(i, Quoted(f) + " is not finite");
  return value;
}

long CsvReader::Integer(size_t i) const {
  const std::string_view f = fields_[i];
  long value = 0;
  const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), value);
  if (ec != std::errc() || ptr != f.data() + f.size() || f.empty())
    Fail(i, Quoted(f) + " is not an integer");
  return value;
}

void CsvReader::Fail(size_t i, const std::string& message) const {
  throw DatasetError(path_ + ":" + std::to_string(line_) + ": field '" + columns_[i] +
                     "': " + message);
}

void CsvReader::FailRow(const std::string& message) const {
  throw DatasetError(path_ + ":" + std::to_string(line_) + ": " + message);
}

}  // namespace glimpse::internal
