// A tiny test harness for the host tests of the firmware core (no gtest needed).
// TEST(name) { CHECK(cond); CHECK_EQ(a, b); }  -- main() in test_main.cpp runs them all and
// prints "N passed, N failed".
#ifndef IAJR_MINI_TEST_H
#define IAJR_MINI_TEST_H

#include <stdio.h>

#include <sstream>
#include <string>
#include <vector>

namespace mini_test {

struct Case {
  const char* name;
  void (*fn)();
};

inline std::vector<Case>& registry() {
  static std::vector<Case> r;
  return r;
}

struct Registrar {
  Registrar(const char* name, void (*fn)()) { registry().push_back(Case{name, fn}); }
};

inline int& failures_in_case() {
  static int n = 0;
  return n;
}

inline void fail(const char* file, int line, const std::string& what) {
  ++failures_in_case();
  fprintf(stderr, "  %s:%d: %s\n", file, line, what.c_str());
}

template <typename A, typename B>
void check_eq(const A& a, const B& b, const char* ea, const char* eb, const char* file, int line) {
  if (!(a == b)) {
    std::ostringstream os;
    os << "CHECK_EQ(" << ea << ", " << eb << ") failed: " << +a << " != " << +b;
    fail(file, line, os.str());
  }
}

inline void check_eq(const std::string& a, const std::string& b, const char* ea, const char* eb,
                     const char* file, int line) {
  if (a != b) fail(file, line, std::string("CHECK_EQ(") + ea + ", " + eb + ") failed: \"" + a +
                                   "\" != \"" + b + "\"");
}

}  // namespace mini_test

#define TEST(name)                                                      \
  static void test_##name();                                            \
  static mini_test::Registrar registrar_##name(#name, &test_##name);    \
  static void test_##name()

#define CHECK(cond)                                                                 \
  do {                                                                              \
    if (!(cond)) mini_test::fail(__FILE__, __LINE__, "CHECK(" #cond ") failed");     \
  } while (0)

#define CHECK_EQ(a, b) mini_test::check_eq((a), (b), #a, #b, __FILE__, __LINE__)

#endif
