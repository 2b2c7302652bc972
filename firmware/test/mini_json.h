// Minimal JSON reader for the shared test vectors (objects, arrays, strings without \u escapes
// beyond ASCII, numbers, true/false/null). Test code only.
#ifndef IAJR_MINI_JSON_H
#define IAJR_MINI_JSON_H

#include <stdlib.h>

#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace mini_json {

struct Value {
  enum Kind { Null, Bool, Number, String, Array, Object } kind = Null;
  bool b = false;
  double num = 0;
  std::string str;
  std::vector<Value> arr;
  std::map<std::string, Value> obj;

  const Value& operator[](const std::string& k) const {
    auto it = obj.find(k);
    if (it == obj.end()) throw std::runtime_error("missing key " + k);
    return it->second;
  }
  const Value& operator[](size_t i) const { return arr.at(i); }
  bool has(const std::string& k) const { return obj.count(k) != 0; }
  size_t size() const { return kind == Array ? arr.size() : obj.size(); }
  long long as_int() const { return static_cast<long long>(num); }
};

class Parser {
 public:
  explicit Parser(const std::string& s) : s_(s), i_(0) {}
  Value parse() {
    Value v = value();
    ws();
    if (i_ != s_.size()) throw std::runtime_error("trailing characters");
    return v;
  }

 private:
  void ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\n' || s_[i_] == '\r' || s_[i_] == '\t')) ++i_;
  }
  char peek() {
    ws();
    if (i_ >= s_.size()) throw std::runtime_error("unexpected end");
    return s_[i_];
  }
  void expect(char c) {
    if (peek() != c) throw std::runtime_error(std::string("expected ") + c);
    ++i_;
  }
  Value value() {
    const char c = peek();
    Value v;
    if (c == '{') {
      v.kind = Value::Object;
      ++i_;
      if (peek() == '}') {
        ++i_;
        return v;
      }
      for (;;) {
        std::string k = string_();
        expect(':');
        v.obj[k] = value();
        if (peek() == ',') {
          ++i_;
          continue;
        }
        expect('}');
        return v;
      }
    }
    if (c == '[') {
      v.kind = Value::Array;
      ++i_;
      if (peek() == ']') {
        ++i_;
        return v;
      }
      for (;;) {
        v.arr.push_back(value());
        if (peek() == ',') {
          ++i_;
          continue;
        }
        expect(']');
        return v;
      }
    }
    if (c == '"') {
      v.kind = Value::String;
      v.str = string_();
      return v;
    }
    if (s_.compare(i_, 4, "true") == 0) {
      i_ += 4;
      v.kind = Value::Bool;
      v.b = true;
      return v;
    }
    if (s_.compare(i_, 5, "false") == 0) {
      i_ += 5;
      v.kind = Value::Bool;
      return v;
    }
    if (s_.compare(i_, 4, "null") == 0) {
      i_ += 4;
      return v;
    }
    const char* start = s_.c_str() + i_;
    char* end = 0;
    v.num = strtod(start, &end);
    if (end == start) throw std::runtime_error("bad value");
    i_ += static_cast<size_t>(end - start);
    v.kind = Value::Number;
    return v;
  }
  std::string string_() {
    expect('"');
    std::string out;
    while (i_ < s_.size() && s_[i_] != '"') {
      char c = s_[i_++];
      if (c == '\\') {
        const char e = s_[i_++];
        switch (e) {
          case 'n': out += '\n'; break;
          case 't': out += '\t'; break;
          case 'u': {
            const long code = strtol(s_.substr(i_, 4).c_str(), 0, 16);
            i_ += 4;
            out += static_cast<char>(code < 128 ? code : '?');
            break;
          }
          default: out += e; break;
        }
      } else {
        out += c;
      }
    }
    ++i_;
    return out;
  }
  const std::string& s_;
  size_t i_;
};

inline Value parse(const std::string& text) {
  Parser p(text);
  return p.parse();
}

}  // namespace mini_json

#endif
