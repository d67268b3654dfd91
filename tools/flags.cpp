#include "tools/flags.h"

#include <cctype>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace mondi::cli {
namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (auto& x : v) s += (s.empty() ? "" : " ") + x;
  return s;
}
template <class T> std::string join_num(const std::vector<T>& v) {
  std::ostringstream os;
  for (size_t i = 0; i < v.size(); ++i) os << (i ? " " : "") << v[i];
  return os.str();
}
std::string num(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}
void check_range(const std::string& flag, const Range& r, double v, const std::string& text) {
  if (!r.contains(v)) throw std::invalid_argument(flag + ": " + text + " is outside the valid range " + r.str());
}
int parse_int(const std::string& flag, const std::string& s, const Range& r) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || *end || std::isspace(static_cast<unsigned char>(s[0])))
    throw std::invalid_argument(flag + ": expected an integer, got '" + s + "'");
  if (errno == ERANGE || v < INT_MIN || v > INT_MAX) throw std::invalid_argument(flag + ": " + s + " is outside the valid range " + r.str());
  check_range(flag, r, double(v), s);
  return int(v);
}
double parse_double(const std::string& flag, const std::string& s, const Range& r) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end || std::isspace(static_cast<unsigned char>(s[0])))
    throw std::invalid_argument(flag + ": expected a number, got '" + s + "'");
  if (!std::isfinite(v)) throw std::invalid_argument(flag + ": expected a finite number, got '" + s + "'");
  check_range(flag, r, v, s);
  return v;
}
bool parse_bool(const std::string& flag, const std::string& s) {
  if (s == "1" || s == "true" || s == "yes" || s == "on") return true;
  if (s == "0" || s == "false" || s == "no" || s == "off") return false;
  throw std::invalid_argument(flag + ": expected true/false, got '" + s + "'");
}

}  // namespace

bool Range::contains(double x) const {
  if (special && x == *special) return true;
  return (lo_open ? x > lo : x >= lo) && x <= hi;
}

std::string Range::str() const {
  const double big = std::numeric_limits<double>::max();
  std::string s;
  if (lo == -big && hi == big) s = "any number";
  else if (hi == big) s = (lo_open ? "> " : ">= ") + num(lo);
  else s = (lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + "]";
  if (special) s += " or " + num(*special);
  return s;
}

Flags::Flags(std::string program, std::string description)
    : program_(std::move(program)), description_(std::move(description)) {}

void Flags::add_string(const std::string& n, const std::string& h, std::string* d, std::string def, bool req) {
  *d = def;
  flags_.push_back({n, h, def, Kind::String, d, req, false, Range{}});
}
void Flags::add_int(const std::string& n, const std::string& h, int* d, int def, Range r) {
  *d = def;
  flags_.push_back({n, h, std::to_string(def), Kind::Int, d, false, false, r});
}
void Flags::add_double(const std::string& n, const std::string& h, double* d, double def, Range r) {
  *d = def;
  std::ostringstream os;
  os << def;
  flags_.push_back({n, h, os.str(), Kind::Double, d, false, false, r});
}
void Flags::add_bool(const std::string& n, const std::string& h, bool* d, bool def) {
  *d = def;
  flags_.push_back({n, h, def ? "true" : "false", Kind::Bool, d, false, false, Range{}});
}
void Flags::add_strings(const std::string& n, const std::string& h, std::vector<std::string>* d,
                        std::vector<std::string> def, bool req) {
  *d = def;
  flags_.push_back({n, h, join(def), Kind::Strings, d, req, false, Range{}});
}
void Flags::add_doubles(const std::string& n, const std::string& h, std::vector<double>* d, std::vector<double> def,
                        Range r) {
  *d = def;
  flags_.push_back({n, h, join_num(def), Kind::Doubles, d, false, false, r});
}
void Flags::add_ints(const std::string& n, const std::string& h, std::vector<int>* d, std::vector<int> def, Range r) {
  *d = def;
  flags_.push_back({n, h, join_num(def), Kind::Ints, d, false, false, r});
}

Flags::Flag* Flags::find(const std::string& name) {
  for (auto& f : flags_)
    if (f.name == name) return &f;
  return nullptr;
}

bool Flags::was_set(const std::string& name) const {
  for (auto& f : flags_)
    if (f.name == name) return f.set;
  return false;
}

std::string Flags::help() const {
  std::ostringstream os;
  os << "usage: " << program_ << " [flags]\n\n" << description_ << "\n\nflags:\n";
  for (auto& f : flags_) {
    os << "  " << f.name;
    switch (f.kind) {
      case Kind::Int: os << " INT"; break;
      case Kind::Double: os << " NUM"; break;
      case Kind::String: os << " STR"; break;
      case Kind::Strings: os << " STR..."; break;
      case Kind::Doubles: os << " NUM..."; break;
      case Kind::Ints: os << " INT..."; break;
      case Kind::Bool: break;
    }
    os << "\n      " << f.help;
    const bool numeric = f.kind == Kind::Int || f.kind == Kind::Double || f.kind == Kind::Ints || f.kind == Kind::Doubles;
    if (f.required) os << " (required)";
    else if (!f.def.empty()) os << " (default: " << f.def << (numeric ? "; valid: " + f.range.str() : "") << ")";
    else if (numeric) os << " (valid: " << f.range.str() << ")";
    os << "\n";
  }
  os << "  --help\n      show this message\n";
  return os.str();
}

bool Flags::parse(const std::vector<std::string>& args) {
  try {
    for (size_t i = 0; i < args.size(); ++i) {
      std::string a = args[i];
      if (a == "--help" || a == "-h") {
        std::fputs(help().c_str(), stdout);
        exit_code_ = 0;
        return false;
      }
      if (a.rfind("--", 0) != 0) throw std::invalid_argument("unexpected argument '" + a + "'");
      std::string value;
      bool has_value = false;
      if (auto eq = a.find('='); eq != std::string::npos) {
        value = a.substr(eq + 1);
        a = a.substr(0, eq);
        has_value = true;
      }
      Flag* f = find(a);
      bool negated = false;
      if (!f && a.rfind("--no_", 0) == 0) {
        f = find("--" + a.substr(5));
        negated = f && f->kind == Kind::Bool;
        if (!negated) f = nullptr;
      }
      if (!f) throw std::invalid_argument("unknown flag '" + a + "' (see --help)");
      f->set = true;
      auto next_value = [&]() -> std::string {
        if (has_value) return value;
        if (i + 1 >= args.size() || args[i + 1].rfind("--", 0) == 0)
          throw std::invalid_argument(f->name + ": missing value");
        return args[++i];
      };
      auto list_values = [&]() {
        std::vector<std::string> v;
        if (has_value) v.push_back(value);
        while (i + 1 < args.size() && args[i + 1].rfind("--", 0) != 0) v.push_back(args[++i]);
        if (v.empty()) throw std::invalid_argument(f->name + ": missing value");
        return v;
      };
      switch (f->kind) {
        case Kind::String: *static_cast<std::string*>(f->dst) = next_value(); break;
        case Kind::Int: *static_cast<int*>(f->dst) = parse_int(f->name, next_value(), f->range); break;
        case Kind::Double: *static_cast<double*>(f->dst) = parse_double(f->name, next_value(), f->range); break;
        case Kind::Bool:
          *static_cast<bool*>(f->dst) = negated ? false : has_value ? parse_bool(f->name, value) : true;
          break;
        case Kind::Strings: *static_cast<std::vector<std::string>*>(f->dst) = list_values(); break;
        case Kind::Doubles: {
          std::vector<double> v;
          for (auto& s : list_values()) v.push_back(parse_double(f->name, s, f->range));
          *static_cast<std::vector<double>*>(f->dst) = v;
          break;
        }
        case Kind::Ints: {
          std::vector<int> v;
          for (auto& s : list_values()) v.push_back(parse_int(f->name, s, f->range));
          *static_cast<std::vector<int>*>(f->dst) = v;
          break;
        }
      }
    }
    for (auto& f : flags_)
      if (f.required && !f.set) throw std::invalid_argument(f.name + " is required (see --help)");
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s: %s\n", program_.c_str(), e.what());
    exit_code_ = 2;
    return false;
  }
  return true;
}

std::string peek_flag(const std::vector<std::string>& args, const std::string& name, const std::string& fallback,
                      bool boolean) {
  std::string v = fallback;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == name) {
      if (boolean) v = "1";
      else if (i + 1 < args.size() && args[i + 1].rfind("--", 0) != 0) v = args[i + 1];
    } else if (a.rfind(name + "=", 0) == 0) {
      v = a.substr(name.size() + 1);
    } else if (boolean && a == "--no_" + name.substr(2)) {
      v = "0";
    }
  }
  return v;
}

bool is_true(const std::string& value) {
  return value == "1" || value == "true" || value == "yes" || value == "on";
}

}  // namespace mondi::cli
