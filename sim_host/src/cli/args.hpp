// A small command-line option parser for ddfsam_sim: `--name value` options and `--flag`s after a
// command's positional arguments. Every option a command reads is declared first, so unknown or
// malformed options are reported by name (exit code 2) instead of being ignored.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace ddfsam::sim::cli {

class Args {
 public:
  Args(int argc, char** argv, int first);

  /// Declares options before parse(): value options take one argument, flags none.
  void option(const std::string& name) { values_allowed_.insert(name); }
  void flag(const std::string& name) { flags_allowed_.insert(name); }
  /// Splits positionals from options; false with error() on an unknown option or missing value.
  bool parse();

  const std::vector<std::string>& positionals() const { return positionals_; }
  bool has(const std::string& name) const { return values_.count(name) || flags_.count(name); }
  bool helpRequested() const { return help_; }
  std::string str(const std::string& name, const std::string& fallback) const;
  /// Typed getters: false with error() if present but not a valid number in [lo, hi].
  bool number(const std::string& name, double lo, double hi, double* out);
  bool integer(const std::string& name, long long lo, long long hi, long long* out);
  /// Every value given for a repeatable option, in order.
  std::vector<std::string> all(const std::string& name) const;
  const std::string& error() const { return error_; }

 private:
  std::vector<std::string> raw_;
  std::set<std::string> values_allowed_, flags_allowed_;
  std::multimap<std::string, std::string> values_;
  std::set<std::string> flags_;
  std::vector<std::string> positionals_;
  std::string error_;
  bool help_ = false;
};

}  // namespace ddfsam::sim::cli
