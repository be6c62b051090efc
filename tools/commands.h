// Each `flexvo` subcommand registers itself on the CLI11 app; one file per subcommand.
#pragma once

#include <CLI/CLI.hpp>

namespace flexvo::cli {

// Thrown by a subcommand to end the program with this exit status after it has said why
// (`flexvo run` stopped by SIGINT: 130, by SIGTERM: 143).
struct ExitStatus {
  int code;
};

void register_devices(CLI::App& app);
void register_bench(CLI::App& app);
void register_rig(CLI::App& app);
void register_synth(CLI::App& app);
void register_run(CLI::App& app);
// Under `flexvo bench`:
void register_bench_pipeline(CLI::App& bench);
void register_track_bench(CLI::App& bench);
void register_eval(CLI::App& app);
void register_view(CLI::App& app);

}  // namespace flexvo::cli
