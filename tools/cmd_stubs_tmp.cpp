// Temporary: registration points filled by the rig and synth commands while they land.
#include "tools/commands.h"
namespace flexvo::cli {
__attribute__((weak)) void register_rig(CLI::App&) {}
__attribute__((weak)) void register_synth(CLI::App&) {}
}  // namespace flexvo::cli
