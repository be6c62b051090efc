// `flexvo view RUN_DIR`: the run's point cloud, trajectory (and ground truth), rig, per-frame
// parameters and keyframe maps in the browser, served on 127.0.0.1 until Ctrl-C; or --export:
// the same page as one self-contained HTML file.
#include <pthread.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <fstream>
#include <iostream>

#include "runtime/error.h"
#include "tools/commands.h"
#include "vo/io/dataset.h"
#ifdef FLEXVO_HAVE_VIEWER
#include "tools/view/page.h"
#include "tools/view/run_view.h"
#include "tools/view/view_server.h"
#endif

namespace flexvo::cli {
namespace {

struct ViewOptions {
  std::string run_dir;
  std::string dataset;
  std::string port = "8077";
  std::string export_path;
};

#ifdef FLEXVO_HAVE_VIEWER
void view(const ViewOptions& o) {
  const int port = view::parse_port(o.port, "--port");
  std::unique_ptr<Dataset> dataset;
  if (!o.dataset.empty()) dataset = open_dataset(o.dataset, DatasetFormat::kAuto, DatasetOptions{});
  view::LoadOptions lo;
  lo.dataset = dataset.get();
  lo.inline_data = !o.export_path.empty();
  const nlohmann::json doc = view::load_run(o.run_dir, lo);
  const size_t poses = doc["frames"].size(), points = doc["cloud"]["count"].get<size_t>();
  if (!o.export_path.empty()) {
    const std::string page = view::exported_page(doc);
    std::ofstream f(o.export_path, std::ios::binary);
    if (!f || !f.write(page.data(), std::streamsize(page.size())) || !(f.flush()))
      throw Error(o.export_path + ": cannot write: " + std::strerror(errno));
    std::cerr << "flexvo view: wrote " << o.export_path << " (" << poses << " poses, " << points
              << " points, " << page.size() / 1024 << " KiB)\n";
    return;
  }
  // SIGINT and SIGTERM are taken by sigwait below: blocked before the server starts its
  // threads, which inherit the mask, so that no thread of httplib's is interrupted by them.
  sigset_t stop_signals, old_mask;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, &old_mask);
  const std::string text = doc.dump();
  int signo = 0;
  {
    view::ViewServer server(o.run_dir, [&text] { return text; }, false);
    int bound = 0;
    try {
      bound = server.start(port, "--port");
    } catch (...) {
      pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
      throw;
    }
    std::cerr << "flexvo view: " << o.run_dir << " (" << poses << " poses, " << points
              << " points) at http://127.0.0.1:" << bound << "/ ; Ctrl-C stops" << std::endl;
    sigwait(&stop_signals, &signo);
    server.stop();
  }
  pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
  std::cerr << "flexvo view: stopped (" << (signo == SIGINT ? "SIGINT" : "SIGTERM") << ")\n";
}
#else
void view(const ViewOptions&) {
  throw Error("flexvo was built without the viewer (libcpp-httplib-dev or libjs-three not found)");
}
#endif

}  // namespace

void register_view(CLI::App& app) {
  auto o = std::make_shared<ViewOptions>();
  auto* cmd = app.add_subcommand(
      "view", "Show a run (flexvo run --out) in the browser: cloud, trajectory, rig, parameters");
  cmd->add_option("run", o->run_dir, "The run's folder (the --out of flexvo run)")->required();
  cmd->add_option("--dataset", o->dataset, "The run's dataset: draws its ground truth");
  cmd->add_option("--port", o->port, "Port on 127.0.0.1 (0: any free one)")->capture_default_str();
  cmd->add_option("--export", o->export_path,
                  "Write the page as one self-contained HTML file instead of serving it");
  cmd->callback([o] { view(*o); });
}

}  // namespace flexvo::cli
