// The served and the exported page: index.html with its scripts by URL or inline.
#include "tools/view/page.h"

#include "runtime/error.h"

namespace flexvo::view {
namespace assets {
std::string_view page_html();
std::string_view viewer_js();
std::string_view three_js();
std::string_view orbit_controls_js();
}  // namespace assets

namespace {

constexpr std::string_view kScripts = "<!-- flexvo:scripts -->";

std::string with_scripts(const std::string& scripts) {
  std::string page(assets::page_html());
  const size_t at = page.find(kScripts);
  if (at == std::string::npos) throw Error("viewer page: no " + std::string(kScripts) + " marker");
  page.replace(at, kScripts.size(), scripts);
  return page;
}

// Text inside <script>: "</" would end the element early. In JSON it is only inside strings,
// where "<\/" means the same; the embedded scripts hold none (checked in the tests).
std::string script_safe(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    out += text[i];
    if (text[i] == '<' && i + 1 < text.size() && text[i + 1] == '/') out += '\\';
  }
  return out;
}

}  // namespace

std::string_view viewer_js() { return assets::viewer_js(); }
std::string_view three_js() { return assets::three_js(); }
std::string_view orbit_controls_js() { return assets::orbit_controls_js(); }

std::string served_page(bool live) {
  return with_scripts(std::string(live ? "<script>window.flexvoLive = true;</script>\n" : "") +
                      "<script src=\"three.min.js\"></script>\n<script src=\"OrbitControls.js\"></script>\n"
                      "<script src=\"viewer.js\"></script>");
}

std::string exported_page(const nlohmann::json& run) {
  std::string s;
  s += "<script type=\"application/json\" id=\"flexvo-data\">" + script_safe(run.dump()) +
       "</script>\n";
  for (std::string_view js : {three_js(), orbit_controls_js(), viewer_js()})
    s += "<script>" + std::string(js) + "</script>\n";
  return with_scripts(s);
}

}  // namespace flexvo::view
