// The viewer's HTTP server (see view_server.h).
#include "tools/view/view_server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>

#include "runtime/error.h"
#include "tools/view/page.h"
#include "tools/view/run_view.h"
// Last: through <resolv.h> it defines a macro `_res`, a parameter name in Eigen's headers.
#include <httplib.h>

namespace flexvo::view {
namespace {

namespace fs = std::filesystem;

constexpr const char* kHost = "127.0.0.1";

// Why 127.0.0.1:port cannot be bound, or "" when it can: httplib's bind reports only failure.
// SO_REUSEADDR as the server's own socket, so a port in TIME_WAIT counts as free.
std::string bind_error(int port) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  if (s < 0) return std::strerror(errno);
  int yes = 1;
  ::setsockopt(s, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(uint16_t(port));
  ::inet_pton(AF_INET, kHost, &a.sin_addr);
  std::string why;
  if (::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) why = std::strerror(errno);
  ::close(s);
  return why;
}

bool read_file(const fs::path& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  *out = ss.str();
  return true;
}

}  // namespace

int parse_port(const std::string& text, const std::string& option) {
  const bool digits = !text.empty() && text.size() <= 5 &&
                      text.find_first_not_of("0123456789") == std::string::npos;
  if (!digits || std::stoi(text) > 65535)
    throw Error(option + ": expected a port 0..65535 (0: any free port), found '" + text + "'");
  return std::stoi(text);
}

void check_port(int port, const std::string& option) {
  if (port == 0) return;
  const std::string why = bind_error(port);
  if (!why.empty())
    throw Error(option + ": cannot listen on " + kHost + ":" + std::to_string(port) + ": " + why);
}

ViewServer::ViewServer(fs::path run_dir, std::function<std::string()> document, bool live)
    : dir_(std::move(run_dir)), document_(std::move(document)), live_(live),
      server_(std::make_unique<httplib::Server>()) {
  auto& s = *server_;
  // Only SO_REUSEADDR: httplib's default adds SO_REUSEPORT, with which a second viewer on the
  // same port would bind too and take half the connections.
  s.set_socket_options([](int sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  // One request per connection: httplib waits out an idle keep-alive connection's timeout
  // before its thread ends, which would hold stop() that long; a local page makes a handful.
  s.set_keep_alive_max_count(1);
  // A browser that takes nothing for 1 s is closed: its thread would otherwise wait in a
  // blocked write, and stop() with it.
  s.set_write_timeout(1);
  s.Get("/", [live](const httplib::Request&, httplib::Response& res) {
    res.set_content(served_page(live), "text/html; charset=utf-8");
  });
  auto script = [&s](const char* path, std::string_view (*text)()) {
    s.Get(path, [text](const httplib::Request&, httplib::Response& res) {
      res.set_content(std::string(text()), "text/javascript; charset=utf-8");
      res.set_header("Cache-Control", "max-age=3600");
    });
  };
  script("/viewer.js", viewer_js);
  script("/three.min.js", three_js);
  script("/OrbitControls.js", orbit_controls_js);
  // No icon: answered, so that the browser logs no failed request.
  s.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) { res.status = 204; });
  s.Get("/api/run", [this](const httplib::Request&, httplib::Response& res) {
    try {
      res.set_content(document_(), "application/json");
    } catch (const std::exception& e) {
      res.status = 500;
      res.set_content(e.what(), "text/plain");
    }
  });
  s.Get("/api/cloud", [this](const httplib::Request& req, httplib::Response& res) {
    try {
      const size_t from = std::stoull(req.get_param_value("from"));
      const size_t to = std::stoull(req.get_param_value("to"));
      res.set_content(read_cloud_range(dir_ / "cloud.ply", from, to), "application/octet-stream");
    } catch (const std::exception& e) {
      res.status = 400;
      res.set_content(e.what(), "text/plain");
    }
  });
  // Keyframe previews only: the name is one file of keyframes/, nothing else of the disk.
  s.Get(R"(/api/file/keyframes/([0-9]{6}_cam[0-9]+_invdepth\.png))",
        [this](const httplib::Request& req, httplib::Response& res) {
          std::string bytes;
          if (!read_file(dir_ / "keyframes" / req.matches[1].str(), &bytes)) {
            res.status = 404;
            return;
          }
          res.set_content(bytes, "image/png");
        });
  if (!live_) return;
  s.Get("/api/events", [this](const httplib::Request&, httplib::Response& res) {
    auto client = std::make_shared<Client>();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      clients_.push_back(client);
    }
    res.set_header("Cache-Control", "no-cache");
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, client](size_t, httplib::DataSink& sink) {
          Event e;
          bool have = false, last = false;
          {
            std::unique_lock<std::mutex> lock(mutex_);
            // A comment every 2 s when idle: a closed browser shows as a failed write.
            wake_.wait_for(lock, std::chrono::seconds(2),
                           [&] { return stopping_ || !client->queue.empty(); });
            if (!client->queue.empty()) {
              e = std::move(client->queue.front());
              client->queue.pop_front();
              have = true;
            }
            last = stopping_ && client->queue.empty();
          }
          std::string out = ":\n\n";
          if (have) {
            std::string data = e.data;
            if (expand_) {
              try {
                data = expand_(e.name, e.data);
              } catch (const std::exception&) {
                // sent as it is: the page fetches what it lacks
              }
            }
            out = "event: " + e.name + "\ndata: " + data + "\n\n";
          }
          if ((have || !last) && !sink.write(out.data(), out.size())) return false;
          if (last) sink.done();
          return true;
        },
        [this, client](bool) {
          std::lock_guard<std::mutex> lock(mutex_);
          clients_.remove(client);
        });
  });
}

ViewServer::~ViewServer() { stop(); }

int ViewServer::start(int port, const std::string& option) {
  if (port != 0) {
    check_port(port, option);
    if (!server_->bind_to_port(kHost, port))
      throw Error(option + ": cannot listen on " + kHost + ":" + std::to_string(port));
  } else {
    port = server_->bind_to_any_port(kHost);
    if (port <= 0) throw Error(option + ": cannot listen on any port of " + kHost);
  }
  thread_ = std::thread([this] { server_->listen_after_bind(); });
  return port;
}

void ViewServer::publish(const std::string& event, const std::string& data) {
  const Event message{event, data};
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return;
    for (auto& c : clients_) {
      if (c->queue.size() >= kQueueLimit) {
        c->queue.pop_front();
        ++dropped_;
      }
      c->queue.push_back(message);
    }
  }
  wake_.notify_all();
}

void ViewServer::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ && !thread_.joinable()) return;
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) {
    // The event streams send what is queued and end (above) before the sockets close; a
    // stalled browser is closed by the write timeout (1 s) meanwhile.
    for (int i = 0; i < 300; ++i) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (clients_.empty()) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    server_->stop();
    thread_.join();
  }
}

size_t ViewServer::dropped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_;
}

size_t ViewServer::queued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  size_t n = 0;
  for (const auto& c : clients_) n += c->queue.size();
  return n;
}

size_t ViewServer::clients() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return clients_.size();
}

}  // namespace flexvo::view
