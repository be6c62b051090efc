// The viewer's server (tools/view/view_server.h) without a browser: events reach a reading
// client complete and in order; a client that reads nothing costs dropped events, never more
// than the queue's bound of memory, and does not hold up stop().
#include <gtest/gtest.h>

#ifdef FLEXVO_HAVE_VIEWER

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>

#include "support/test_support.h"
#include "tools/view/view_server.h"

namespace flexvo {
namespace {

using Clock = std::chrono::steady_clock;

// A connection to 127.0.0.1:port that asks for the event stream.
int open_events(int port) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(uint16_t(port));
  ::inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  EXPECT_EQ(::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  const std::string get = "GET /api/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  EXPECT_EQ(::send(s, get.data(), get.size(), 0), ssize_t(get.size()));
  return s;
}

bool wait_for_clients(const view::ViewServer& server, size_t n) {
  for (int i = 0; i < 500 && server.clients() != n; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return server.clients() == n;
}

// Reads until `want` is in the text, the stream ends or 10 s pass.
std::string read_until(int s, const std::string& want, bool* ended) {
  std::string text;
  *ended = false;
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (text.find(want) == std::string::npos && Clock::now() < deadline) {
    pollfd p{s, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    char buf[4096];
    const ssize_t n = ::recv(s, buf, sizeof(buf), 0);
    if (n <= 0) {
      *ended = true;
      break;
    }
    text.append(buf, size_t(n));
  }
  return text;
}

TEST(ViewServer, EventsArriveCompleteAndInOrder) {
  view::ViewServer server(test::temp_dir("view_server_order"), [] { return "{}"; }, true);
  const int port = server.start(0, "--view");
  ASSERT_GT(port, 0);
  const int s = open_events(port);
  ASSERT_TRUE(wait_for_clients(server, 1));
  for (int i = 0; i < 100; ++i) server.publish("frame", "{\"frame\":" + std::to_string(i) + "}");
  server.publish("end", "{}");
  bool ended = false;
  const std::string text = read_until(s, "event: end\n", &ended);
  size_t at = 0;
  for (int i = 0; i < 100; ++i) {
    at = text.find("event: frame\ndata: {\"frame\":" + std::to_string(i) + "}\n\n", at);
    ASSERT_NE(at, std::string::npos) << "event " << i << " missing or out of order";
  }
  EXPECT_EQ(server.dropped(), 0u);
  // stop() ends the stream (the chunked response's last chunk) and joins.
  server.stop();
  const std::string rest = read_until(s, "0\r\n\r\n", &ended);
  EXPECT_NE((text + rest).find("0\r\n\r\n"), std::string::npos);
  ::close(s);
}

TEST(ViewServer, ABrowserThatReadsNothingCostsDroppedEventsNotMemory) {
  view::ViewServer server(test::temp_dir("view_server_slow"), [] { return "{}"; }, true);
  const int port = server.start(0, "--view");
  const int s = open_events(port);
  ASSERT_TRUE(wait_for_clients(server, 1));
  // 24 MB of events: more than the sockets' buffers take, so the queue fills.
  const std::string payload(8192, 'x');
  size_t most = 0;
  for (int i = 0; i < 3000; ++i) {
    server.publish("frame", payload);
    most = std::max(most, server.queued());
  }
  EXPECT_LE(most, view::ViewServer::kQueueLimit);
  EXPECT_GT(server.dropped(), 1000u);
  // The stalled connection does not hold stop() beyond the server's write timeout (1 s).
  const auto t0 = Clock::now();
  server.stop();
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 3.0);
  ::close(s);
}

}  // namespace
}  // namespace flexvo

#endif  // FLEXVO_HAVE_VIEWER
