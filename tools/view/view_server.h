// The viewer's HTTP server (cpp-httplib) on 127.0.0.1: the page and its scripts, the run's
// document (api/run), cloud points by range (api/cloud), keyframe previews (api/file/...) and,
// for a live run, Server-Sent Events (api/events) with every frame and keyframe as it is made.
//
// Every browser gets a bounded queue of events: publish() never blocks and never lets memory
// grow with a slow or stalled browser; when a queue is full its oldest event is dropped and
// counted (the page refetches the cloud by range, so a dropped keyframe costs no points while
// the run goes on). The queues hold short notices; the expansion (set_expand: a keyframe's
// points and previews) is made on the server's thread as the event is sent, one at a time.
#pragma once

#include <condition_variable>
#include <deque>
#include <filesystem>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace httplib {
class Server;
}

namespace flexvo::view {

// "PORT" -> 0..65535 (0: any free port); throws flexvo::Error naming `option`.
int parse_port(const std::string& text, const std::string& option);
// Throws ViewServer::start's error now when 127.0.0.1:port cannot be bound (a port in use), so
// that a run can refuse it before it touches anything.
void check_port(int port, const std::string& option);

class ViewServer {
 public:
  // `document` gives api/run's JSON (called per request: a live run reads its folder as it is
  // then); `run_dir` holds cloud.ply and keyframes/.
  ViewServer(std::filesystem::path run_dir, std::function<std::string()> document, bool live);
  ~ViewServer();
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  // Binds 127.0.0.1:port (0: any free one) and serves from a thread of its own; returns the
  // port. Throws flexvo::Error "<option>: cannot listen on 127.0.0.1:<port>: <reason>".
  int start(int port, const std::string& option);
  // What an event's data becomes on the wire (called on the server's threads); before start().
  using Expand = std::function<std::string(const std::string& event, const std::string& data)>;
  void set_expand(Expand expand) { expand_ = std::move(expand); }
  // Queues `data` (one line of JSON) as event `event` for every connected browser.
  void publish(const std::string& event, const std::string& data);
  // Sends what is queued (a browser that takes nothing for a second is closed), ends the event
  // streams and joins every server thread. Idempotent.
  void stop();

  size_t dropped() const;
  size_t clients() const;
  // Events waiting in the browsers' queues now (at most kQueueLimit each).
  size_t queued() const;
  static constexpr size_t kQueueLimit = 256;

 private:
  struct Event {
    std::string name, data;
  };
  struct Client {
    std::deque<Event> queue;
  };

  std::filesystem::path dir_;
  std::function<std::string()> document_;
  bool live_;
  Expand expand_;
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::list<std::shared_ptr<Client>> clients_;
  bool stopping_ = false;
  size_t dropped_ = 0;
};

}  // namespace flexvo::view
