#include "tests/test_utils.h"

#include <sys/wait.h>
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
  const auto dir =
      std::filesystem::temp_directory_path() / ("autotour_test_" + std::to_string(::getpid()) +
                                                "_" + std::to_string(counter++) + "_" + name);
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

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

int CountLines(const std::string& path) {
  std::ifstream in(path);
  int n = 0;
  std::string line;
  while (std::getline(in, line)) ++n;
  return n;
}

int RunShell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

Eigen::Vector3d RandomVector(double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return {u(TestRng()), u(TestRng()), u(TestRng())};
}

Eigen::Vector3d RandomUnitVector() {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(n(TestRng()), n(TestRng()), n(TestRng()));
  } while (v.norm() < 1e-3);
  return v.normalized();
}

double Mean(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x / static_cast<double>(v.size());
  return m;
}

double CoefficientOfVariation(const std::vector<double>& v) {
  const double m = Mean(v);
  double var = 0;
  for (double x : v) var += (x - m) * (x - m) / static_cast<double>(v.size());
  return std::sqrt(var) / m;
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
