#include "sensorclouds/view/client.hpp"

#include <fmt/core.h>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <thread>

#include "sensorclouds/view/beast.hpp"
#include "sensorclouds/view/server.hpp"

namespace sc::view {

using namespace wire;

struct ViewClient::Impl : std::enable_shared_from_this<ViewClient::Impl> {
  net::io_context io{1};
  std::optional<net::executor_work_guard<net::io_context::executor_type>> work;
  websocket::stream<beast::tcp_stream> ws{io};
  beast::flat_buffer buffer;
  std::thread thread;

  mutable std::mutex mutex;
  std::condition_variable advertised_cv;
  std::vector<ClientChannel> channels;
  std::string server_name;
  std::map<std::uint32_t, std::uint32_t> subscriptions;  // id -> channel
  std::map<std::string, std::string> last;
  ClientCounts counts;
  bool closed = false;
  int close_code = 0;
  bool keep_last = true;
  bool low_priority = false;

  // The server's thread only.
  bool paused = false, reading = false, writing = false;
  std::deque<std::pair<bool, std::string>> out;  // (binary, bytes)

  void read() {
    if (paused || reading || closed_now()) return;
    reading = true;
    ws.async_read(buffer, [self = shared_from_this()](error_code ec, std::size_t n) {
      self->reading = false;
      self->on_read(ec, n);
    });
  }
  bool closed_now() const {
    const std::lock_guard lock(mutex);
    return closed;
  }
  void on_read(error_code ec, std::size_t n) {
    if (ec) {
      const std::lock_guard lock(mutex);
      closed = true;
      close_code = static_cast<int>(ws.reason().code);
      advertised_cv.notify_all();
      return;
    }
    const bool text = ws.got_text();
    {
      const std::lock_guard lock(mutex);
      counts.bytes += n;
      if (text) {
        on_text(beast::buffers_to_string(buffer.data()));
      } else {
        on_binary(buffer.cdata());
      }
    }
    buffer.consume(buffer.size());
    read();
  }
  void on_text(const std::string& data) {
    const nlohmann::json j = nlohmann::json::parse(data, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("op")) {
      ++counts.malformed;
      return;
    }
    const std::string op = j["op"].get<std::string>();
    if (op == "serverInfo") {
      server_name = j.value("name", "");
    } else if (op == "advertise") {
      for (const auto& c : j["channels"]) {
        channels.push_back({c["id"].get<std::uint32_t>(), c["topic"].get<std::string>(),
                            c["encoding"].get<std::string>(), c["schemaName"].get<std::string>(),
                            c["schema"].get<std::string>(),
                            c.value("schemaEncoding", std::string())});
      }
      advertised_cv.notify_all();
    } else if (op == "status") {
      ++counts.status_messages;
      counts.last_status = j.value("message", "");
    }
  }
  void on_binary(net::const_buffer frame) {
    const auto* data = static_cast<const char*>(frame.data());
    if (frame.size() < 13 || data[0] != 0x01) {
      ++counts.malformed;
      return;
    }
    std::uint32_t id = 0;
    std::memcpy(&id, data + 1, 4);
    const auto it = subscriptions.find(id);
    if (it == subscriptions.end()) {
      ++counts.unknown_subscription;
      return;
    }
    for (const ClientChannel& c : channels) {
      if (c.id != it->second) continue;
      ++counts.messages[c.topic];
      if (counts.arrivals.size() < 10000) counts.arrivals.push_back(c.topic);
      if (keep_last) last[c.topic].assign(data + 13, frame.size() - 13);
    }
  }
  void send(bool binary, std::string bytes) {
    net::post(io, [self = shared_from_this(), binary, bytes = std::move(bytes)]() mutable {
      self->out.emplace_back(binary, std::move(bytes));
      if (!self->writing) self->write();
    });
  }
  void write() {
    if (out.empty()) return;
    writing = true;
    ws.binary(out.front().first);
    ws.async_write(net::buffer(out.front().second),
                   [self = shared_from_this()](error_code ec, std::size_t) {
                     self->writing = false;
                     self->out.pop_front();
                     if (ec) {
                       self->out.clear();  // the connection failed: nothing more goes out
                     } else {
                       self->write();
                     }
                   });
  }
};

ViewClient::ViewClient(const std::string& host, std::uint16_t port, double timeout_s,
                       bool keep_last)
    : impl_(std::make_shared<Impl>()) {
  Impl& m = *impl_;
  m.keep_last = keep_last;
  m.low_priority = std::getenv("SC_VIEW_CLIENT_NICE") != nullptr;
  tcp::resolver resolver(m.io);
  beast::get_lowest_layer(m.ws).connect(resolver.resolve(host, std::to_string(port)));
  m.ws.set_option(websocket::stream_base::decorator([](websocket::request_type& req) {
    req.set(http::field::sec_websocket_protocol, kSubprotocol);
  }));
  m.ws.read_message_max(256u << 20);
  websocket::response_type res;
  error_code ec;
  m.ws.handshake(res, fmt::format("{}:{}", host, port), "/", ec);
  if (ec) {
    throw std::runtime_error(fmt::format("handshake with {}:{} failed: {} (HTTP {})", host, port,
                                         ec.message(), res.result_int()));
  }
  m.work.emplace(m.io.get_executor());
  net::post(m.io, [&m] { m.read(); });
  m.thread = std::thread([&m] {
    if (m.low_priority) lower_thread_priority(19);
    m.io.run();
  });
  bool advertised = false;
  {
    std::unique_lock lock(m.mutex);
    advertised = m.advertised_cv.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] {
      return !m.channels.empty() || m.closed;
    }) && !m.channels.empty();
  }
  if (!advertised) {
    stop(m);
    throw std::runtime_error(fmt::format("{}:{} advertised no channels", host, port));
  }
}

// Closes the socket and lets the thread finish every handler (each holds the Impl).
void ViewClient::stop(Impl& m) {
  net::post(m.io, [&m] {
    error_code ec;
    beast::get_lowest_layer(m.ws).socket().close(ec);
  });
  m.work.reset();
  if (m.thread.joinable()) m.thread.join();
}

ViewClient::~ViewClient() {
  if (impl_) stop(*impl_);
}

std::vector<ClientChannel> ViewClient::channels() const {
  const std::lock_guard lock(impl_->mutex);
  return impl_->channels;
}

std::string ViewClient::server_name() const {
  const std::lock_guard lock(impl_->mutex);
  return impl_->server_name;
}

void ViewClient::subscribe(std::uint32_t subscription_id, std::uint32_t channel_id) {
  {
    const std::lock_guard lock(impl_->mutex);
    impl_->subscriptions[subscription_id] = channel_id;
  }
  send_text(
      nlohmann::json{{"op", "subscribe"},
                     {"subscriptions", {{{"id", subscription_id}, {"channelId", channel_id}}}}}
          .dump());
}

void ViewClient::subscribe_all() {
  for (const ClientChannel& c : channels()) subscribe(c.id + 1, c.id);
}

void ViewClient::pause(bool paused) {
  net::post(impl_->io, [m = impl_, paused] {
    m->paused = paused;
    m->read();
  });
}

void ViewClient::send_text(std::string text) {
  impl_->send(false, std::move(text));
}

void ViewClient::send_binary(std::string bytes) {
  impl_->send(true, std::move(bytes));
}

ClientCounts ViewClient::counts() const {
  const std::lock_guard lock(impl_->mutex);
  return impl_->counts;
}

bool ViewClient::closed() const {
  return impl_->closed_now();
}

int ViewClient::close_code() const {
  const std::lock_guard lock(impl_->mutex);
  return impl_->close_code;
}

std::optional<std::string> ViewClient::last(const std::string& topic) const {
  const std::lock_guard lock(impl_->mutex);
  const auto it = impl_->last.find(topic);
  if (it == impl_->last.end()) return std::nullopt;
  return it->second;
}

int handshake_status(const std::string& host, std::uint16_t port, bool offer_subprotocol) {
  net::io_context io;
  beast::tcp_stream stream(io);
  tcp::resolver resolver(io);
  stream.connect(resolver.resolve(host, std::to_string(port)));
  http::request<http::empty_body> req(http::verb::get, "/", 11);
  req.set(http::field::host, fmt::format("{}:{}", host, port));
  req.set(http::field::upgrade, "websocket");
  req.set(http::field::connection, "upgrade");
  req.set(http::field::sec_websocket_key, "dGhlIHNhbXBsZSBub25jZQ==");
  req.set(http::field::sec_websocket_version, "13");
  if (offer_subprotocol) req.set(http::field::sec_websocket_protocol, kSubprotocol);
  http::write(stream, req);
  beast::flat_buffer buffer;
  http::response_parser<http::empty_body> parser;
  parser.skip(true);  // a 101 has no body; a refusal's is not needed
  error_code ec;
  http::read_header(stream, buffer, parser, ec);
  return ec ? -1 : parser.get().result_int();
}

}  // namespace sc::view
