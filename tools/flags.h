#pragma once
// A small command-line flag parser shared by the sub-commands.
//   Flags f("mondi synth", "Generates a synthetic VOID-style dataset.");
//   auto& out = f.add("--output_path", "folder to write", "");        // string
//   int n = 0;  f.add_int("--n_train", "training triplets", &n, 100);
//   if (!f.parse(args)) return f.exit_code();   // prints --help or the error
// Accepts "--name value" and "--name=value"; list flags take every value up to the next "--flag".
// Unknown flags, missing values, malformed numbers and values outside a numeric flag's range are
// errors that name the flag (and the range); --help prints every range. Integers are parsed without
// wrap-around, and NaN or infinite numbers are never accepted.
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace mondi::cli {

// The valid values of a numeric flag: lo ≤ x ≤ hi (lo < x when lo_open), or exactly `special` (a
// sentinel such as -1 = "dataset default").
struct Range {
  double lo = -std::numeric_limits<double>::max(), hi = std::numeric_limits<double>::max();
  bool lo_open = false;
  std::optional<double> special;
  Range or_value(double v) const {
    Range r = *this;
    r.special = v;
    return r;
  }
  bool contains(double x) const;
  std::string str() const;
};
inline Range between(double lo, double hi) { return {lo, hi, false, std::nullopt}; }
inline Range above(double lo, double hi) { return {lo, hi, true, std::nullopt}; }  // lo < x ≤ hi
constexpr double kIntMax = 2147483647.0;

class Flags {
 public:
  Flags(std::string program, std::string description);
  void add_string(const std::string& name, const std::string& help, std::string* dst, std::string def,
                  bool required = false);
  void add_int(const std::string& name, const std::string& help, int* dst, int def, Range range);
  void add_double(const std::string& name, const std::string& help, double* dst, double def, Range range);
  void add_bool(const std::string& name, const std::string& help, bool* dst, bool def);  // --x / --no_x / --x=0
  void add_strings(const std::string& name, const std::string& help, std::vector<std::string>* dst,
                   std::vector<std::string> def, bool required = false);
  void add_doubles(const std::string& name, const std::string& help, std::vector<double>* dst,
                   std::vector<double> def, Range range);
  void add_ints(const std::string& name, const std::string& help, std::vector<int>* dst, std::vector<int> def,
                Range range);

  // false when the caller should return exit_code(): 0 after --help, 2 after an error.
  bool parse(const std::vector<std::string>& args);
  int exit_code() const { return exit_code_; }
  std::string help() const;
  bool was_set(const std::string& name) const;

 private:
  enum class Kind { String, Int, Double, Bool, Strings, Doubles, Ints };
  struct Flag {
    std::string name, help, def;
    Kind kind;
    void* dst;
    bool required = false, set = false;
    Range range;
  };
  Flag* find(const std::string& name);
  std::string program_, description_;
  std::vector<Flag> flags_;
  int exit_code_ = 0;
};

// A command line that is wrong as a whole (a missing or contradictory flag, a value outside its choices)
// found after parsing: `mondi` prints it like a parse error and exits with 2, as for any flag error.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// The value flag `name` is given in args, before the full parse, for flags whose value sets the
// defaults of others (e.g. --dataset): the last "--name V" or "--name=V", or `fallback`. A boolean flag
// (boolean = true) reads "--name" as "1", "--no_name" as "0" and "--name=V" as V. The full parse
// still validates the value.
std::string peek_flag(const std::vector<std::string>& args, const std::string& name, const std::string& fallback,
                      bool boolean = false);
// true for the texts a boolean flag accepts as true (1, true, yes, on).
bool is_true(const std::string& value);

}  // namespace mondi::cli
