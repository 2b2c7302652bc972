// Host unit tests of the firmware core. Usage: iajr_core_tests [path/to/protocol_vectors.json]
// (default: the path compiled in as IAJR_VECTORS_PATH). Prints "N passed, N failed".
#include <stdio.h>
#include <stdlib.h>

#include <fstream>
#include <sstream>
#include <string>

#include "mini_json.h"
#include "mini_test.h"
#include "test_support.h"

#ifndef IAJR_VECTORS_PATH
#define IAJR_VECTORS_PATH "../test/vectors/protocol_vectors.json"
#endif

static mini_json::Value g_vectors;

const mini_json::Value& vectors() { return g_vectors; }

int main(int argc, char** argv) {
  const char* path = argc > 1 ? argv[1] : IAJR_VECTORS_PATH;
  std::ifstream in(path);
  if (!in) {
    fprintf(stderr, "cannot open the shared test vectors %s\n", path);
    return 2;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    g_vectors = mini_json::parse(ss.str());
  } catch (const std::exception& e) {
    fprintf(stderr, "cannot parse %s: %s\n", path, e.what());
    return 2;
  }
  int passed = 0, failed = 0;
  for (const auto& c : mini_test::registry()) {
    mini_test::failures_in_case() = 0;
    try {
      c.fn();
    } catch (const std::exception& e) {
      mini_test::fail(__FILE__, __LINE__, std::string("exception: ") + e.what());
    }
    if (mini_test::failures_in_case() == 0) {
      ++passed;
      printf("PASS %s\n", c.name);
    } else {
      ++failed;
      printf("FAIL %s\n", c.name);
    }
  }
  printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
