// The `flexvo` command line: devices, bench, rig, synth, run, eval, view.
#include <exception>
#include <iostream>

#include "runtime/error.h"
#include "tools/commands.h"
#include "vo/version.h"

int main(int argc, char** argv) {
  CLI::App app{"flexvo: direct visual odometry for flexible multi-camera rigs (Vulkan compute)"};
  app.set_version_flag("--version", std::string("flexvo ") + flexvo::kVersion);
  app.require_subcommand(1);
  flexvo::cli::register_devices(app);
  flexvo::cli::register_bench(app);
  flexvo::cli::register_rig(app);
  flexvo::cli::register_synth(app);
  flexvo::cli::register_run(app);
  flexvo::cli::register_eval(app);
  flexvo::cli::register_view(app);
  // CLI11 only says "a subcommand is required" for a mistyped one: name it and the valid ones.
  if (argc > 1 && argv[1][0] != '-') {
    std::string known;
    bool found = false;
    for (const auto* sub : app.get_subcommands([](CLI::App*) { return true; })) {
      found |= sub->get_name() == argv[1];
      known += (known.empty() ? "" : ", ") + sub->get_name();
    }
    if (!found) {
      std::cerr << "error: unknown command '" << argv[1] << "' (commands: " << known
                << "; see flexvo --help)\n";
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every usage error (unknown option, missing argument) 2.
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const flexvo::cli::ExitStatus& e) {
    return e.code;
  } catch (const flexvo::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
