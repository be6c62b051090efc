// `flexvo run` on live cameras (--camera, --gstreamer): the options, their checks against the
// other inputs, the --frames count, and the drop counts of the status line.
#pragma once

#include <CLI/CLI.hpp>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "vo/io/dataset.h"

namespace flexvo::cli {

struct LiveArgs {
  std::string cameras;                 // --camera: V4L2 indices or device paths, comma-separated
  std::vector<std::string> pipelines;  // --gstreamer: one pipeline per camera, in rig order
  double sync_tolerance_ms = 0;        // --sync-tolerance-ms; not given: from the frame rate
  size_t queue = 4;                    // --queue
  bool no_drop = false;                // --no-drop
  // Which of the options above were given (the checks name them).
  std::vector<std::string> given;
  bool any_source() const { return !cameras.empty() || !pipelines.empty(); }
  // "--camera LIST" or "--gstreamer" as the run's start-up line names the input.
  std::string source_text() const;
};

// Adds --camera, --gstreamer, --sync-tolerance-ms, --queue and --no-drop to `cmd`; call
// note_given() in the command's callback.
void add_live_options(CLI::App* cmd, LiveArgs* a);
void note_given(CLI::App* cmd, LiveArgs* a);

// What else the command line gave, for the checks (empty / false: not given).
struct OtherInputs {
  std::string dataset, video, topics, gt, format, rig;
  bool fps_given = false;
  double fps = 0;
};

// Without a live source: throws naming the first live-only option given.
void refuse_live_only_options(const LiveArgs& a);
// The live source, every option checked first: no dataset, --video, --topics, --gt or --format
// beside it, --rig given, one kind of source. Throws flexvo::Error naming the option.
std::unique_ptr<Dataset> open_live(const LiveArgs& a, const OtherInputs& other);
// --frames with live cameras: "N" (stop after N frames) or "" (until Ctrl-C or a camera ends:
// returns 0).
size_t parse_live_frames(const std::string& spec);
// "dropped 12 (queue 10, unpaired 2)" for the status line.
std::string drops_text(const FrameDrops& total);

}  // namespace flexvo::cli
