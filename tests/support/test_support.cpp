// Test main: turns validation on where installed and fails any test during which the
// validation layer spoke.
#include "support/test_support.h"

#include <array>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>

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

}  // namespace flexvo::test

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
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
