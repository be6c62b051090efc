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
#include "rigs/rig.h"

namespace flexvo::test {

// Two parallel pinhole cameras, width x height, fx = fy = f, principal point at the centre
// ((w-1)/2, (h-1)/2), camera 1 `baseline` metres along the rig's x axis.
inline Rig parallel_stereo_rig(int width, int height, double f, double baseline) {
  Rig rig;
  for (int c = 0; c < 2; ++c) {
    CameraCalibration cam;
    cam.name = "cam" + std::to_string(c);
    cam.width = width;
    cam.height = height;
    cam.fx = cam.fy = f;
    cam.cx = 0.5 * (width - 1);
    cam.cy = 0.5 * (height - 1);
    cam.rig_from_cam.translation() = Eigen::Vector3d(baseline * c, 0, 0);
    rig.cameras.push_back(cam);
  }
  return rig;
}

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
// The same as a string, for command lines.
std::string cli();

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

// The whole content of a text file ("" when it cannot be read).
std::string read_text(const std::filesystem::path& path);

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
