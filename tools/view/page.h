// The viewer page (tools/view/page/: index.html, viewer.js) and Debian's three.js, embedded at
// build time (cmake/FlexvoEmbed.cmake).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace flexvo::view {

// The page as the server sends it: scripts by URL (three.min.js, OrbitControls.js, viewer.js),
// the run's document fetched from api/run; live: the events of api/events too.
std::string served_page(bool live);
// One self-contained file: every script and the run's document inline.
std::string exported_page(const nlohmann::json& run);

std::string_view viewer_js();
std::string_view three_js();
std::string_view orbit_controls_js();

}  // namespace flexvo::view
