#include <gtest/gtest.h>

#include "autotour/io/read_scan.h"
#include "tests/test_utils.h"
