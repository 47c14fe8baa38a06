// Line-oriented text input shared by the real-data importers (importer_mrclam.cpp,
// importer_victoria.cpp): whole-file reads that refuse binary junk, a tokenizing line reader that
// reports file:line, and strict number parsing. Internal to sim_host/src.
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace ddfsam::sim::import_text {

// --- text input ------------------------------------------------------------------------------

inline bool readWholeFile(const std::string& path, std::string* text, std::string* error) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    *error = path + ": no such file";
    return false;
  }
  if (!std::filesystem::is_regular_file(path, ec)) {
    *error = path + ": not a regular file";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open";
    return false;
  }
  text->clear();
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size < (std::uintmax_t(1) << 32)) text->reserve(static_cast<std::size_t>(size) + 1);
  char buffer[1 << 16];
  while (in) {
    in.read(buffer, sizeof buffer);
    text->append(buffer, static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) {
    *error = path + ": read error";
    return false;
  }
  // A NUL inside the text would end strtod's view of a token early: treat it as garbage.
  if (text->find('\0') != std::string::npos) {
    *error = path + ": contains a NUL byte (not a text file)";
    return false;
  }
  return true;
}

// Splits text into lines (LF or CRLF) and lines into whitespace-separated tokens; skips blank
// lines and lines whose first token starts with '#'.
class LineReader {
 public:
  LineReader(const std::string& text, std::string name) : text_(text), name_(std::move(name)) {}

  // Raw pointers rather than string_view accessors: this loop reads ~30 MB for one MRCLAM
  // folder, and unoptimized (sanitizer) builds do not inline the accessors.
  bool next(std::vector<std::string_view>* tokens) {
    const char* const text_end = text_.data() + text_.size();
    while (pos_ < text_.size()) {
      const char* p = text_.data() + pos_;
      const char* q = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(text_end - p)));
      const char* const line_end = q != nullptr ? q : text_end;
      pos_ = static_cast<std::size_t>(line_end - text_.data()) + 1;
      ++line_;
      tokens->clear();
      while (p < line_end) {
        while (p < line_end && isSpace(*p)) ++p;
        const char* b = p;
        while (p < line_end && !isSpace(*p)) ++p;
        if (p > b) tokens->emplace_back(b, static_cast<std::size_t>(p - b));
      }
      if (tokens->empty() || (*tokens)[0][0] == '#') continue;
      return true;
    }
    return false;
  }
  int line() const { return line_; }
  /// "file:line: reason"
  std::string where(const std::string& reason) const { return name_ + ":" + std::to_string(line_) + ": " + reason; }

 private:
  static bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
  const std::string& text_;
  std::string name_;
  std::size_t pos_ = 0;
  int line_ = 0;
};

// Tokens point into a NUL-terminated buffer and end at whitespace or the buffer's end, so strtod /
// strtoll can parse them in place: they stop at the token's end, which must be where they stop.
inline bool parseDouble(std::string_view token, double* out) {
  if (token.empty() || token.size() > 64) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(token.data(), &end);
  if (end != token.data() + token.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

inline bool parseInt(std::string_view token, long long* out) {
  if (token.empty() || token.size() > 24) return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(token.data(), &end, 10);
  if (end != token.data() + token.size() || errno == ERANGE) return false;
  *out = v;
  return true;
}

inline std::string quoted(std::string_view t) {
  std::string s(t.substr(0, 40));
  if (t.size() > 40) s += "...";
  return "'" + s + "'";
}

// Reads a table of exactly `cols` numeric columns; integer columns are flagged in `is_int`.
struct Row {
  double v[5];
  int line;
};

inline bool readTable(const std::string& path, const std::string& display, int cols, const bool* is_int,
               std::vector<Row>* rows, std::string* error) {
  std::string text;
  if (!readWholeFile(path, &text, error)) return false;
  LineReader reader(text, display);
  std::vector<std::string_view> tok;
  while (reader.next(&tok)) {
    if (static_cast<int>(tok.size()) != cols) {
      *error = reader.where("expected " + std::to_string(cols) + " columns, got " + std::to_string(tok.size()));
      return false;
    }
    Row r{};
    r.line = reader.line();
    for (int c = 0; c < cols; ++c) {
      if (is_int[c]) {
        long long n = 0;
        if (!parseInt(tok[c], &n) || n < -1000000000LL || n > 1000000000LL) {
          *error = reader.where("column " + std::to_string(c + 1) + ": not an integer: " + quoted(tok[c]));
          return false;
        }
        r.v[c] = static_cast<double>(n);
      } else if (!parseDouble(tok[c], &r.v[c])) {
        *error = reader.where("column " + std::to_string(c + 1) + ": not a finite number: " + quoted(tok[c]));
        return false;
      }
    }
    rows->push_back(r);
  }
  return true;
}

}  // namespace ddfsam::sim::import_text
