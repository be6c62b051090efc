// `flexvo devices`: lists the Vulkan devices and what flexvo would pick.
#include <iostream>

#include <nlohmann/json.hpp>

#include "runtime/context.h"
#include "runtime/error.h"
#include "tools/commands.h"

namespace flexvo::cli {

void register_devices(CLI::App& app) {
  auto* cmd = app.add_subcommand("devices", "List Vulkan devices (FLEXVO_DEVICE=<index|name> picks one)");
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "Print JSON");
  cmd->callback([json] {
    const auto devices = vk::list_devices();
    if (devices.empty())
      throw Error("no Vulkan device found: install mesa-vulkan-drivers (CPU driver) or a GPU driver");
    vk::Context ctx;  // honours FLEXVO_DEVICE: shows which one flexvo uses
    if (*json) {
      nlohmann::json out = nlohmann::json::array();
      for (const auto& d : devices)
        out.push_back({{"index", d.index}, {"name", d.name}, {"type", d.type}, {"driver", d.driver},
                       {"vulkan", d.api_version}, {"subgroup_size", d.subgroup_size},
                       {"subgroup_arithmetic", d.subgroup_arithmetic},
                       {"timestamp_period_ns", d.timestamp_period_ns},
                       {"timestamp_valid_bits", d.timestamp_valid_bits},
                       {"selected", d.index == ctx.info().index}});
      std::cout << out.dump(2) << "\n";
      return;
    }
    for (const auto& d : devices)
      std::cout << (d.index == ctx.info().index ? "* " : "  ") << describe(d) << "\n";
    std::cout << "(* = used by flexvo; set FLEXVO_DEVICE=<index or name substring> to choose)\n";
  });
}

}  // namespace flexvo::cli
