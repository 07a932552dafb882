#pragma once

// Shared test helpers: the seeded generator, paths to the shared data, numeric tolerances, the
// finite-difference helper and Eigen matchers (STYLE.md, items 3 and 4).

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "autotour/core/error.h"

namespace autotour::testing {

inline constexpr unsigned kTestSeed = 20261213u;

// True in a build under AddressSanitizer (GCC defines __SANITIZE_ADDRESS__, clang reports the
// feature), where a test that limits the address space cannot run: ASan reserves terabytes.
#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kUnderAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kUnderAddressSanitizer = true;
#else
inline constexpr bool kUnderAddressSanitizer = false;
#endif
#else
inline constexpr bool kUnderAddressSanitizer = false;
#endif
std::mt19937_64& TestRng();

// Root of ../shared/data (env AUTOTOUR_SHARED_DATA overrides), or nullopt when it is absent.
std::optional<std::string> SharedDataDir();
// Absolute path of a file under the shared data; the test is skipped (loudly) when it is absent.
#define AT_SHARED_DATA_OR_SKIP(var, relative)                               \
  std::string var;                                                          \
  do {                                                                      \
    auto dir__ = ::autotour::testing::SharedDataDir();                      \
    if (!dir__) GTEST_SKIP() << "SKIPPED LOUDLY: ../shared/data is absent"; \
    var = *dir__ + "/" + (relative);                                        \
  } while (0)

// Path of a file in the project's source tree (e.g. "data/sample/room.ply").
std::string SourcePath(const std::string& relative);
// A fresh empty directory under the system temp dir, unique per test.
std::string MakeTempDir();
// Writes bytes to a file, returning its path in a fresh temp dir.
std::string WriteTempFile(const std::string& name, const std::string& bytes);
// The bytes of a file ("" when it cannot be read).
std::string ReadFile(const std::string& path);
// The lines of a text file (a last line without its newline counts).
int CountLines(const std::string& path);
// Runs a shell command (std::system) and returns its exit code, or 128 + the signal that ended it
// (the shell's convention).
int RunShell(const std::string& command);

// Calls f, expects it to throw an InputError, and returns that error (for its message and where).
template <typename F>
InputError ExpectInputError(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError thrown";
  return InputError("none");
}

// A vector with coordinates uniform in [-scale, scale], and a uniformly random unit vector, both
// from TestRng().
Eigen::Vector3d RandomVector(double scale);
Eigen::Vector3d RandomUnitVector();

// The mean of v and its coefficient of variation (standard deviation / mean, population).
double Mean(const std::vector<double>& v);
double CoefficientOfVariation(const std::vector<double>& v);

template <typename T>
inline constexpr T kTolerance = T(10) * std::numeric_limits<T>::epsilon();
// Step for central differences in scalar type T (cube root of eps balances truncation/rounding).
template <typename T>
inline const T kFiniteDiffStep = std::cbrt(std::numeric_limits<T>::epsilon());

// Central-difference Jacobian of f: R^n -> R^m at x, with step h.
Eigen::MatrixXd NumericJacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f,
                                const Eigen::VectorXd& x, double h = kFiniteDiffStep<double>);

// Relative error, falling back to absolute below a scale of 1.
inline double RelativeError(double actual, double expected) {
  return std::abs(actual - expected) / std::max(1.0, std::abs(expected));
}

// EigenNear(expected, tol): every coefficient within tol, relative (absolute near zero). The
// failure message prints expected, actual and difference.
MATCHER_P2(EigenNear, expected, tol, "") {
  const Eigen::MatrixXd a = arg.template cast<double>();
  const Eigen::MatrixXd e = expected.template cast<double>();
  if (a.rows() != e.rows() || a.cols() != e.cols()) {
    *result_listener << "size " << a.rows() << "x" << a.cols() << " vs " << e.rows() << "x"
                     << e.cols();
    return false;
  }
  const double scale = std::max(1.0, e.cwiseAbs().maxCoeff());
  const double diff = (a - e).cwiseAbs().maxCoeff();
  if (diff <= tol * scale) return true;
  Eigen::IOFormat fmt(8, 0, ", ", "\n", "[", "]");
  *result_listener << "\nexpected:\n"
                   << e.format(fmt) << "\nactual:\n"
                   << a.format(fmt) << "\ndifference:\n"
                   << (a - e).format(fmt) << "\nmax |diff| " << diff << " > " << tol * scale;
  return false;
}

}  // namespace autotour::testing
