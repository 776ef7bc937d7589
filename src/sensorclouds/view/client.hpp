// A Foxglove WebSocket client for the viewer's own tests and benchmark: it connects with the
// foxglove.websocket.v1 subprotocol, reads serverInfo and advertise, subscribes to channels and
// counts the message frames it receives, on its own thread (Boost.Beast). It can stop reading
// (a stalled viewer) and send anything (a misbehaving one).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace sc::view {

struct ClientChannel {
  std::uint32_t id = 0;
  std::string topic, encoding, schema_name, schema, schema_encoding;
};

struct ClientCounts {
  std::map<std::string, std::uint64_t> messages;  // per topic
  std::uint64_t bytes = 0;                        // every frame's bytes
  std::uint64_t status_messages = 0;              // {"op": "status"} from the server
  std::uint64_t unknown_subscription = 0;         // frames for a subscription it never made
  std::uint64_t malformed = 0;                    // frames it could not read
  std::string last_status;
  std::vector<std::string> arrivals;  // the topic of each message frame, the first 10,000
};

class ViewClient {
 public:
  /// Connects and waits for the advertised channels (throws std::runtime_error when the
  /// handshake is refused or nothing is advertised within `timeout_s`). Without `keep_last` it
  /// only counts what arrives (a benchmark's reader), and last() has nothing.
  ViewClient(const std::string& host, std::uint16_t port, double timeout_s = 10.0,
             bool keep_last = true);
  ~ViewClient();
  ViewClient(const ViewClient&) = delete;
  ViewClient& operator=(const ViewClient&) = delete;

  std::vector<ClientChannel> channels() const;
  std::string server_name() const;
  /// Subscribes to every advertised channel (subscription id = channel id + 1).
  void subscribe_all();
  void subscribe(std::uint32_t subscription_id, std::uint32_t channel_id);
  /// Stops reading from the socket (true), or reads again (false).
  void pause(bool paused);
  void send_text(std::string text);
  void send_binary(std::string bytes);
  ClientCounts counts() const;
  /// Whether the connection closed, and the close code the server gave (0: none).
  bool closed() const;
  int close_code() const;
  /// The last message of a topic (its payload), if any came.
  std::optional<std::string> last(const std::string& topic) const;

  struct Impl;

 private:
  static void stop(Impl& m);
  std::shared_ptr<Impl> impl_;
};

/// The HTTP status a WebSocket handshake gets (101 when accepted), with or without the
/// subprotocol offered; for the refusal tests.
int handshake_status(const std::string& host, std::uint16_t port, bool offer_subprotocol);

}  // namespace sc::view
