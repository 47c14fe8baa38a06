#include "args.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace ddfsam::sim::cli {

Args::Args(int argc, char** argv, int first) {
  for (int i = first; i < argc; ++i) raw_.emplace_back(argv[i]);
}

bool Args::parse() {
  for (std::size_t i = 0; i < raw_.size(); ++i) {
    const std::string& a = raw_[i];
    if (a == "--help" || a == "-h") {
      help_ = true;
    } else if (a.rfind("--", 0) == 0) {
      const std::string name = a.substr(2);
      if (flags_allowed_.count(name)) {
        flags_.insert(name);
      } else if (values_allowed_.count(name)) {
        if (i + 1 >= raw_.size()) {
          error_ = "option --" + name + " needs a value";
          return false;
        }
        values_.emplace(name, raw_[++i]);
      } else {
        error_ = "unknown option '" + a + "' (try --help)";
        return false;
      }
    } else {
      positionals_.push_back(a);
    }
  }
  return true;
}

std::string Args::str(const std::string& name, const std::string& fallback) const {
  auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

std::vector<std::string> Args::all(const std::string& name) const {
  std::vector<std::string> out;
  auto range = values_.equal_range(name);
  for (auto it = range.first; it != range.second; ++it) out.push_back(it->second);
  return out;
}

bool Args::number(const std::string& name, double lo, double hi, double* out) {
  auto it = values_.find(name);
  if (it == values_.end()) return true;
  const char* s = it->second.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  if (end == s || *end != '\0' || errno != 0 || !std::isfinite(v) || v < lo || v > hi) {
    error_ = "--" + name + " expects a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" +
             it->second + "'";
    return false;
  }
  *out = v;
  return true;
}

bool Args::integer(const std::string& name, long long lo, long long hi, long long* out) {
  auto it = values_.find(name);
  if (it == values_.end()) return true;
  const char* s = it->second.c_str();
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s, &end, 10);
  if (end == s || *end != '\0' || errno != 0 || v < lo || v > hi) {
    error_ = "--" + name + " expects an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" +
             it->second + "'";
    return false;
  }
  *out = v;
  return true;
}

}  // namespace ddfsam::sim::cli
