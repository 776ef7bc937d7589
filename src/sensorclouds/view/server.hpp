// The viewer's server: one port serving the page over HTTP and a WebSocket speaking the Foxglove
// WebSocket protocol v1 (subprotocol foxglove.websocket.v1), on Boost.Beast.
//
//   client -> server   subscribe {id, channelId}..., unsubscribe [id...]; anything else is
//                      answered with a status warning and a log line, and otherwise ignored
//   server -> client   serverInfo and advertise on connect; per subscription, binary message
//                      frames: opcode 0x01, subscription id (u32 LE), receive time (u64 LE ns),
//                      the payload
//
// The server runs on its own thread. publish() never waits: it hands the payload to that thread,
// which queues it for every subscriber whose queue has room (max_queued_bytes) and drops it for
// the others, so a client that stops reading loses frames and the server's memory stays flat.
// A latest-only channel's message waiting for a slow client is replaced by the next one.
// Clients beyond max_clients are refused at the handshake (HTTP 503); a message longer than
// max_message_bytes closes its connection (1009, message too big).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace sc::view {

/// A file the page needs, served at its path ("/" for index.html).
struct Asset {
  std::string_view content_type;
  std::string_view bytes;
};

struct ServerOptions {
  std::string host = "127.0.0.1";  // bind elsewhere only when asked
  std::uint16_t port = 8765;       // 0: any free port (see ViewServer::port())
  std::string name = "sensorclouds";
  std::size_t max_clients = 8;
  std::size_t max_queued_bytes = 16u << 20;   // per client: frames beyond this are dropped
  std::size_t max_message_bytes = 64u << 10;  // per client message: longer closes it
  std::map<std::string, Asset> assets;        // by path
  /// One line per event worth telling (a client connected, a malformed message); stderr when
  /// unset. Called on the server's thread.
  std::function<void(std::string_view)> log;
};

/// A channel as the server advertises it.
struct Channel {
  std::string topic;
  std::string encoding = "json";
  std::string schema_name;
  std::string schema;  // the schema's text (JSON Schema for json)
  std::string schema_encoding = "jsonschema";
  /// A new subscriber gets the channel's last message at once (the static world).
  bool latched = false;
  /// A message still waiting for a slow subscriber is replaced by the channel's next one (a
  /// cloud: the newest matters, not a backlog); otherwise every message is kept (the state)
  /// while the subscriber's queue has room, and goes out ahead of waiting latest-only ones.
  bool latest_only = false;
};

/// What the server did so far; every counter only grows, but clients and queued_bytes.
struct ServerStats {
  std::size_t clients = 0;           // connected now
  std::uint64_t accepted = 0;        // WebSocket clients accepted in all
  std::uint64_t refused = 0;         // turned away at the handshake (too many, no subprotocol)
  std::uint64_t published = 0;       // publish() calls
  std::uint64_t sent = 0;            // message frames queued for a subscriber
  std::uint64_t dropped = 0;         // message frames a subscriber's full queue lost
  std::uint64_t ignored = 0;         // client messages ignored (malformed, unknown, binary)
  std::uint64_t closed_too_big = 0;  // connections closed for a message too big
  std::uint64_t http_requests = 0;
  std::size_t queued_bytes = 0;      // bytes waiting in all clients' queues now
  std::size_t max_queued_bytes = 0;  // the most one client's queue held
};

class ViewServer {
 public:
  explicit ViewServer(ServerOptions options);
  ~ViewServer();  // stops the thread, closes every connection
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  /// Adds a channel; only before start(). Returns its id.
  std::uint32_t add_channel(Channel channel);
  /// Binds and listens (throws std::runtime_error naming the address when it cannot), then
  /// serves on the server's thread.
  void start();
  /// The port bound (the one asked for, or the one the system chose for 0).
  std::uint16_t port() const { return port_; }

  /// Hands one message of a channel to every subscriber; returns at once. Thread-safe.
  void publish(std::uint32_t channel, std::shared_ptr<const std::string> payload,
               std::uint64_t receive_time_ns);
  /// Whether any client subscribes to the channel now (so that a feed skips encoding it).
  bool subscribed(std::uint32_t channel) const;
  ServerStats stats() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  std::uint16_t port_ = 0;
};

/// Lowers the calling thread's scheduling priority by `nice` steps (Linux: per thread): the
/// viewer's threads are best effort beside the cycle's. Needs no privilege; failures are ignored.
void lower_thread_priority(int nice = 10);

/// "HOST:PORT", "PORT" or ":PORT" -> host and port (host 127.0.0.1 when left out). Throws
/// std::invalid_argument naming the text.
std::pair<std::string, std::uint16_t> parse_address(std::string_view text);

}  // namespace sc::view
