// The one translation unit with doctest's main; the tests live in tests/test_*.cpp
// and link against the library built from nuc_c.cpp.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>
