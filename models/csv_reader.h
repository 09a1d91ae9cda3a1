// A strict reader for the numeric CSV files of the dataset format. Every failure
// throws DatasetError "FILE:LINE: field 'NAME': ..." so users can find the bad cell.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace glimpse::internal {

// 'field', for the messages that quote a cell.
std::string Quoted(std::string_view field);

class CsvReader {
 public:
  // Opens `path` and checks that the header is exactly `columns`.
  CsvReader(const std::string& path, std::vector<std::string> columns);

  // Advances to the next data row; false at the end of the file.
  bool Next();

  // The field in column i of the current row, as a finite double / an integer / text.
  double Number(size_t i) const;
  long Integer(size_t i) const;
  std::string_view Text(size_t i) const { return fields_[i]; }

  // Throws DatasetError "FILE:LINE: field 'column i': message".
  [[noreturn]] void Fail(size_t i, const std::string& message) const;
  [[noreturn]] void FailRow(const std::string& message) const;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::vector<std::string> columns_;
  std::string data_;
  size_t pos_ = 0;
  long line_ = 1;
  std::vector<std::string_view> fields_;
};

}  // namespace glimpse::internal
