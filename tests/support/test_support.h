// Shared test helpers: one Vulkan context per test binary (validation on when the layer is
// installed; any message fails the running test), paths to ../shared/data, temp folders,
// error-message expectations, numeric Jacobians, and the one switch for diagnostic output.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <ostream>
#include <string>

#include "runtime/context.h"
#include "runtime/error.h"

namespace flexvo::test {

// The test binary's context. Created on first use with validation enabled when
// VK_LAYER_KHRONOS_validation is installed (FLEXVO_VALIDATION=0 turns it off).
vk::Context& context();

// ../shared/data/<name> beside the checkout (or $FLEXVO_DATA_DIR/<name>). Empty path when
// missing: the caller skips with a notice, except under CI=true where the test fails.
std::filesystem::path data_dir(const std::string& name);

// A fresh, empty folder under the build tree, removed at the start of the next run.
std::filesystem::path temp_dir(const std::string& name);

// Path of a program built by this project (e.g. the flexvo CLI), from the FLEXVO_CLI define.
std::filesystem::path cli_path();

// The message of the flexvo::Error that f throws, or "(no error)": for exact-message tests.
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// Expects the flexvo::Error that `statement` throws to have exactly `message` (an error of
// another type propagates and fails the test; no error reads "(no error)").
#define FLEXVO_EXPECT_ERROR(statement, message) \
  EXPECT_EQ(::flexvo::test::error_of([&] { statement; }), message)

// Success when f throws a flexvo::Error whose message contains every one of `parts`; the
// failure shows the message (or that nothing was thrown). For EXPECT_TRUE.
::testing::AssertionResult error_contains(const std::function<void()>& f,
                                          std::initializer_list<std::string> parts);

// Central differences: column k is (f(x + h_k e_k) - f(x - h_k e_k)) / (2 h_k), with one step
// for every column or one per column.
using VectorFunction = std::function<Eigen::VectorXd(const Eigen::VectorXd&)>;
Eigen::MatrixXd numeric_jacobian(const VectorFunction& f, const Eigen::VectorXd& x, double h);
Eigen::MatrixXd numeric_jacobian(const VectorFunction& f, const Eigen::VectorXd& x,
                                 const Eigen::VectorXd& h);

// Success when every entry of analytic - numeric_jacobian(f, x, h) is below tol in magnitude
// (NaN fails); the failure names the worst column and its error. For EXPECT_TRUE.
::testing::AssertionResult jacobian_matches(const Eigen::MatrixXd& analytic,
                                            const VectorFunction& f, const Eigen::VectorXd& x,
                                            double h, double tol);

// Diagnostic output of the tests (measured figures, debugging detail): off by default, on with
// the test binary's --flexvo_diagnostics argument. The one switch for all of it.
bool diagnostics_enabled();
std::ostream& diag();                                                       // std::cout or nothing
void diagf(const char* format, ...) __attribute__((format(printf, 1, 2)));  // printf or nothing

// Runs a shell command, returns its exit status; stdout+stderr go to `output`.
int run_command(const std::string& command, std::string* output);

}  // namespace flexvo::test

// Use in a test body: skips (or fails under CI) when the data folder is missing.
#define FLEXVO_REQUIRE_DATA(var, name)                                                   \
  const std::filesystem::path var = ::flexvo::test::data_dir(name);                      \
  if (var.empty()) {                                                                     \
    if (std::getenv("CI") && std::string(std::getenv("CI")) == "true")                   \
      FAIL() << "shared data folder " << name << " is missing (expected ../shared/data/" \
             << name << ")";                                                             \
    GTEST_SKIP() << "shared data folder " << name << " not found: skipping";             \
  }
