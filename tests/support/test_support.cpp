// Test main: turns validation on where installed and fails any test during which the
// validation layer spoke; the shared helpers of test_support.h.
#include "support/test_support.h"

#include <array>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "runtime/error.h"

namespace flexvo::test {
namespace {

bool validation_layer_installed() {
  for (const char* dir : {"/usr/share/vulkan/explicit_layer.d", "/etc/vulkan/explicit_layer.d",
                          "/usr/local/share/vulkan/explicit_layer.d"}) {
    if (std::filesystem::exists(std::filesystem::path(dir) / "VkLayer_khronos_validation.json"))
      return true;
  }
  return false;
}

bool& diagnostics_slot() {
  static bool on = false;
  return on;
}

std::unique_ptr<vk::Context>& context_slot() {
  static std::unique_ptr<vk::Context> ctx;
  return ctx;
}

class ValidationListener : public ::testing::EmptyTestEventListener {
 public:
  void OnTestStart(const ::testing::TestInfo&) override { seen_ = count(); }
  void OnTestEnd(const ::testing::TestInfo& info) override {
    auto& ctx = context_slot();
    if (!ctx) return;
    auto messages = ctx->validation_messages();
    if (messages.size() > seen_) {
      std::cerr << "[validation] " << (messages.size() - seen_) << " message(s) in "
                << info.test_suite_name() << "." << info.name() << ":\n";
      for (size_t i = seen_; i < messages.size(); ++i) std::cerr << "  " << messages[i] << "\n";
      failed_ = true;
    }
  }
  bool failed() const { return failed_; }

 private:
  static size_t count() {
    auto& ctx = context_slot();
    return ctx ? ctx->validation_message_count() : 0;
  }
  size_t seen_ = 0;
  bool failed_ = false;
};

}  // namespace

vk::Context& context() {
  auto& ctx = context_slot();
  if (!ctx) {
    auto options = vk::ContextOptions::from_env();
    const char* env = std::getenv("FLEXVO_VALIDATION");
    if (!env) options.validation = validation_layer_installed();
    ctx = std::make_unique<vk::Context>(options);
    std::cerr << "[flexvo test] device: " << vk::describe(ctx->info())
              << (ctx->gpu_assisted_validation() ? ", validation ON (GPU-assisted)"
                  : ctx->validation_enabled()    ? ", validation ON"
                                                 : ", validation off") << "\n";
  }
  return *ctx;
}

std::filesystem::path data_dir(const std::string& name) {
  std::filesystem::path root;
  if (const char* d = std::getenv("FLEXVO_DATA_DIR")) root = d;
  else root = std::filesystem::path(FLEXVO_SOURCE_DIR) / ".." / "shared" / "data";
  auto p = root / name;
  if (!std::filesystem::is_directory(p)) return {};
  return std::filesystem::weakly_canonical(p);
}

std::filesystem::path temp_dir(const std::string& name) {
  auto p = std::filesystem::path(FLEXVO_BINARY_DIR) / "test_tmp" / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

std::filesystem::path cli_path() { return std::filesystem::path(FLEXVO_CLI); }
std::string cli() { return cli_path().string(); }

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int run_command(const std::string& command, std::string* output) {
  std::string full = command + " 2>&1";
  FILE* pipe = popen(full.c_str(), "r");
  if (!pipe) return -1;
  std::array<char, 4096> buf;
  std::string out;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
  int status = pclose(pipe);
  if (output) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

::testing::AssertionResult error_contains(const std::function<void()>& f,
                                          std::initializer_list<std::string> parts) {
  std::string message;
  try {
    f();
    return ::testing::AssertionFailure() << "expected a flexvo::Error, nothing was thrown";
  } catch (const Error& e) {
    message = e.what();
  }
  for (const auto& part : parts)
    if (message.find(part) == std::string::npos)
      return ::testing::AssertionFailure() << "error '" << message << "' lacks '" << part << "'";
  return ::testing::AssertionSuccess();
}

Eigen::MatrixXd numeric_jacobian(const VectorFunction& f, const Eigen::VectorXd& x,
                                 const Eigen::VectorXd& h) {
  Eigen::MatrixXd J(x.size() ? 0 : f(x).size(), 0);
  for (int k = 0; k < x.size(); ++k) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(x.size());
    d[k] = h[k];
    const Eigen::VectorXd col = (f(x + d) - f(x - d)) / (2 * h[k]);
    if (k == 0) J.resize(col.size(), x.size());
    J.col(k) = col;
  }
  return J;
}

Eigen::MatrixXd numeric_jacobian(const VectorFunction& f, const Eigen::VectorXd& x, double h) {
  return numeric_jacobian(f, x, Eigen::VectorXd::Constant(x.size(), h));
}

::testing::AssertionResult jacobian_matches(const Eigen::MatrixXd& analytic,
                                            const VectorFunction& f, const Eigen::VectorXd& x,
                                            double h, double tol) {
  const Eigen::MatrixXd numeric = numeric_jacobian(f, x, h);
  if (numeric.rows() != analytic.rows() || numeric.cols() != analytic.cols())
    return ::testing::AssertionFailure()
           << "analytic Jacobian is " << analytic.rows() << "x" << analytic.cols() << ", numeric "
           << numeric.rows() << "x" << numeric.cols();
  int worst_col = -1;
  double worst = 0;
  for (int k = 0; k < analytic.cols(); ++k) {
    const double e = (analytic.col(k) - numeric.col(k)).cwiseAbs().maxCoeff();
    if (!(e < tol) && (worst_col < 0 || !(e <= worst))) worst_col = k, worst = e;
  }
  if (worst_col < 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "column " << worst_col << ": max |analytic - numeric| "
                                       << worst << ", expected below " << tol << "\nanalytic\n"
                                       << analytic << "\nnumeric\n"
                                       << numeric;
}

bool diagnostics_enabled() { return diagnostics_slot(); }

std::ostream& diag() {
  static std::ostream nothing(nullptr);  // no buffer: every write is dropped
  return diagnostics_enabled() ? std::cout : nothing;
}

void diagf(const char* format, ...) {
  if (!diagnostics_enabled()) return;
  va_list args;
  va_start(args, format);
  std::vprintf(format, args);
  va_end(args);
}

}  // namespace flexvo::test

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--flexvo_diagnostics") == 0) flexvo::test::diagnostics_slot() = true;
  auto* listener = new flexvo::test::ValidationListener;
  ::testing::UnitTest::GetInstance()->listeners().Append(listener);
  int rc = RUN_ALL_TESTS();
  if (listener->failed()) {
    std::cerr << "[validation] FAILED: the Vulkan validation layer reported messages\n";
    rc = 1;
  }
  flexvo::test::context_slot().reset();
  return rc;
}
