#include "tests/test_utils.h"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace autotour::testing {

std::mt19937_64& TestRng() {
  static std::mt19937_64 rng(kTestSeed);
  return rng;
}

std::optional<std::string> SharedDataDir() {
  const char* env = std::getenv("AUTOTOUR_SHARED_DATA");
  std::string dir = (env != nullptr && *env != '\0') ? env : AUTOTOUR_DEFAULT_SHARED_DATA;
  if (!std::filesystem::is_directory(dir)) return std::nullopt;
  return dir;
}

std::string SourcePath(const std::string& relative) {
  return std::string(AUTOTOUR_SOURCE_DIR) + "/" + relative;
}

std::string MakeTempDir() {
  static std::atomic<int> counter{0};
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info != nullptr ? std::string(info->test_suite_name()) + "." + info->name()
                                     : std::string("test");
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  const auto dir = std::filesystem::temp_directory_path() /
                   ("autotour_test_" + std::to_string(::getpid()) + "_" +
                    std::to_string(counter++) + "_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

std::string WriteTempFile(const std::string& name, const std::string& bytes) {
  const std::string path = MakeTempDir() + "/" + name;
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

Eigen::MatrixXd NumericJacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f,
                                const Eigen::VectorXd& x, double h) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    Eigen::VectorXd xp = x, xm = x;
    xp[j] += h;
    xm[j] -= h;
    J.col(j) = (f(xp) - f(xm)) / (2 * h);
  }
  return J;
}

}  // namespace autotour::testing
