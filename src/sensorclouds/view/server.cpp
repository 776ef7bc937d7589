#include "sensorclouds/view/server.hpp"

#include <fmt/core.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <future>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <stdexcept>
#include <thread>

#include "sensorclouds/view/beast.hpp"

namespace sc::view {

using namespace wire;

namespace {

constexpr std::size_t kHeaderBytes = 13;  // opcode, subscription id, receive time

// Whether a Sec-WebSocket-Protocol value (a comma-separated list) offers ours.
bool offers_subprotocol(std::string_view list) {
  while (!list.empty()) {
    const std::size_t comma = list.find(',');
    std::string_view item = list.substr(0, comma);
    while (!item.empty() && (item.front() == ' ' || item.front() == '\t')) item.remove_prefix(1);
    while (!item.empty() && (item.back() == ' ' || item.back() == '\t')) item.remove_suffix(1);
    if (item == kSubprotocol) return true;
    if (comma == std::string_view::npos) break;
    list.remove_prefix(comma + 1);
  }
  return false;
}

std::shared_ptr<const std::string> status_message(int level, std::string_view text) {
  return std::make_shared<const std::string>(
      nlohmann::json{{"op", "status"}, {"level", level}, {"message", text}}.dump());
}

}  // namespace

class WsSession;

struct ViewServer::Impl {
  explicit Impl(ServerOptions o) : options(std::move(o)) {}

  void log(std::string_view line) {
    if (options.log) {
      options.log(line);
    } else {
      fmt::print(stderr, "viewer: {}\n", line);
    }
  }
  template <class F>
  void update(F&& f) {
    const std::lock_guard lock(stats_mutex);
    f(stats);
  }

  ServerOptions options;
  std::vector<Channel> channels;
  std::vector<std::shared_ptr<const std::string>> last;  // per channel; the server's thread only
  std::unique_ptr<std::atomic<int>[]> subscribers;       // per channel
  std::shared_ptr<const std::string> server_info, advertise;
  std::set<WsSession*> sessions;  // the server's thread only
  std::size_t reserved = 0;       // clients accepted or in their handshake (server's thread)
  mutable std::mutex stats_mutex;
  ServerStats stats;
  std::thread thread;
  std::optional<net::io_context> io;
  std::optional<tcp::acceptor> acceptor;

  void accept();
};

namespace {

// Rate-limits a client's log lines to one a second, counting what it held back.
class LogLimit {
 public:
  bool allow() {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::seconds(1)) {
      ++held_;
      return false;
    }
    last_ = now;
    return true;
  }
  std::uint64_t take_held() { return std::exchange(held_, 0); }

 private:
  std::chrono::steady_clock::time_point last_{};
  std::uint64_t held_ = 0;
};

}  // namespace

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket socket, ViewServer::Impl& server)
      : ws_(std::move(socket)), server_(server) {
    error_code ec;
    const tcp::endpoint e = beast::get_lowest_layer(ws_).socket().remote_endpoint(ec);
    peer_ = ec ? "?" : fmt::format("{}:{}", e.address().to_string(), e.port());
  }
  ~WsSession() {
    for (const auto& [id, channel] : subscriptions_) --server_.subscribers[channel];
    if (registered_) {
      server_.sessions.erase(this);
      server_.log(fmt::format("client {} left", peer_));
    }
    --server_.reserved;
    server_.update([&](ServerStats& s) {
      s.clients = server_.sessions.size();
      s.queued_bytes -= queued_bytes_;
    });
  }

  void start(http::request<http::string_body> request) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator(
        [name = server_.options.name](websocket::response_type& res) {
          res.set(http::field::sec_websocket_protocol, kSubprotocol);
          res.set(http::field::server, name);
        }));
    ws_.read_message_max(server_.options.max_message_bytes);
    ws_.async_accept(request, [self = shared_from_this()](error_code ec) { self->on_accept(ec); });
  }

  // A channel's message for every subscription to it that has room.
  void deliver(std::uint32_t channel, const std::shared_ptr<const std::string>& payload,
               std::uint64_t time_ns) {
    for (const auto& [id, ch] : subscriptions_)
      if (ch == channel) enqueue(id, channel, payload, time_ns);
  }

  // One message frame of one subscription.
  void enqueue(std::uint32_t id, std::uint32_t channel,
               const std::shared_ptr<const std::string>& payload, std::uint64_t time_ns) {
    const bool latest_only = server_.channels[channel].latest_only;
    Out out{{}, true, payload, id, latest_only};
    out.header[0] = 0x01;
    std::memcpy(out.header.data() + 1, &id, 4);  // little-endian on every target we build for
    std::memcpy(out.header.data() + 5, &time_ns, 8);
    // Newest first: a message of this subscription still waiting (not being written) is
    // replaced, so a client that reads slower than the rate sees the latest, not a backlog.
    const auto waiting = queue_.begin();  // all of the queue waits: current_ is being written
    const auto older = std::find_if(waiting, queue_.end(),
                                    [&](const Out& o) { return o.binary && o.subscription == id; });
    if (latest_only && older != queue_.end()) {
      const std::size_t before = older->payload->size();
      if (queued_bytes_ - before + payload->size() <= server_.options.max_queued_bytes) {
        queued_bytes_ = queued_bytes_ - before + payload->size();
        server_.update([&](ServerStats& s) {
          s.queued_bytes = s.queued_bytes - before + payload->size();
          s.max_queued_bytes = std::max(s.max_queued_bytes, queued_bytes_);
          ++s.dropped;
          ++s.sent;
        });
        *older = std::move(out);
        return;
      }
    }
    if (queued_bytes_ + payload->size() + kHeaderBytes > server_.options.max_queued_bytes) {
      server_.update([](ServerStats& s) { ++s.dropped; });
      return;
    }
    if (latest_only) {
      push(std::move(out));
    } else {
      // Ahead of the clouds waiting: the state must not wait behind megabytes.
      const auto first_cloud =
          std::find_if(waiting, queue_.end(), [](const Out& o) { return o.latest_only; });
      push(std::move(out), first_cloud - queue_.begin());
    }
    server_.update([](ServerStats& s) { ++s.sent; });
  }

  void abort() {
    error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

 private:
  struct Out {
    std::array<char, kHeaderBytes> header;
    bool binary = false;
    std::shared_ptr<const std::string> payload;
    std::uint32_t subscription = 0;  // a message frame's
    bool latest_only = false;
  };

  void on_accept(error_code ec) {
    if (ec) {
      server_.log(fmt::format("client {}: handshake failed: {}", peer_, ec.message()));
      return;
    }
    registered_ = true;
    server_.sessions.insert(this);
    server_.update([&](ServerStats& s) {
      ++s.accepted;
      s.clients = server_.sessions.size();
    });
    server_.log(fmt::format("client {} connected", peer_));
    push({{}, false, server_.server_info});
    push({{}, false, server_.advertise});
    read();
  }

  void read() {
    ws_.async_read(buffer_,
                   [self = shared_from_this()](error_code ec, std::size_t) { self->on_read(ec); });
  }

  void on_read(error_code ec) {
    if (ec) {
      if (ec == websocket::error::message_too_big) {
        server_.update([](ServerStats& s) { ++s.closed_too_big; });
        server_.log(fmt::format("client {}: a message longer than {} bytes: disconnected", peer_,
                                server_.options.max_message_bytes));
      } else if (ec == websocket::error::closed)
        server_.log(fmt::format("client {}: closed the connection ({} {})", peer_,
                                static_cast<int>(ws_.reason().code), ws_.reason().reason.c_str()));
      else if (ec != net::error::operation_aborted)
        server_.log(fmt::format("client {}: connection lost: {}", peer_, ec.message()));
      return;  // closed, failed or aborted: the session ends with its last handler
    }
    if (ws_.got_text()) {
      handle(beast::buffers_to_string(buffer_.data()));
    } else {
      ignore("a binary message (this server takes no client channels)");
    }
    buffer_.consume(buffer_.size());
    read();
  }

  void ignore(std::string_view why) {
    server_.update([](ServerStats& s) { ++s.ignored; });
    if (limit_.allow()) {
      const std::uint64_t held = limit_.take_held();
      server_.log(fmt::format("client {}: ignored {}{}", peer_, why,
                              held == 0 ? "" : fmt::format(" ({} more ignored before)", held)));
      push({{}, false, status_message(1, fmt::format("ignored {}", why))});
    }
  }

  void handle(const std::string& text) {
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
      ignore("a message that is not a JSON object");
      return;
    }
    const auto op = j.find("op");
    if (op == j.end() || !op->is_string()) {
      ignore("a message without an \"op\" string");
      return;
    }
    const std::string& name = op->get_ref<const std::string&>();
    if (name == "subscribe") {
      subscribe(j);
    } else if (name == "unsubscribe") {
      unsubscribe(j);
    } else {
      ignore(fmt::format("the unsupported operation \"{}\"", name.substr(0, 64)));
    }
  }

  static std::optional<std::uint32_t> u32(const nlohmann::json& j, const char* key) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_number_unsigned()) return std::nullopt;
    const std::uint64_t v = it->get<std::uint64_t>();
    if (v > 0xffffffffu) return std::nullopt;
    return static_cast<std::uint32_t>(v);
  }

  void subscribe(const nlohmann::json& j) {
    const auto list = j.find("subscriptions");
    if (list == j.end() || !list->is_array()) {
      ignore("a subscribe without a \"subscriptions\" array");
      return;
    }
    for (const nlohmann::json& s : *list) {
      const std::optional<std::uint32_t> id = s.is_object() ? u32(s, "id") : std::nullopt;
      const std::optional<std::uint32_t> channel =
          s.is_object() ? u32(s, "channelId") : std::nullopt;
      if (!id || !channel) {
        ignore("a subscription without an unsigned \"id\" and \"channelId\"");
        continue;
      }
      if (*channel >= server_.channels.size()) {
        ignore(fmt::format("a subscription to channel {}, which is not advertised", *channel));
        continue;
      }
      if (subscriptions_.contains(*id)) {
        ignore(fmt::format("a second subscription with id {}", *id));
        continue;
      }
      subscriptions_.emplace(*id, *channel);
      ++server_.subscribers[*channel];
      const auto& last = server_.last[*channel];
      if (server_.channels[*channel].latched && last) enqueue(*id, *channel, last, 0);
    }
  }

  void unsubscribe(const nlohmann::json& j) {
    const auto list = j.find("subscriptionIds");
    if (list == j.end() || !list->is_array()) {
      ignore("an unsubscribe without a \"subscriptionIds\" array");
      return;
    }
    for (const nlohmann::json& s : *list) {
      if (!s.is_number_unsigned()) {
        ignore("a subscription id that is not an unsigned number");
        continue;
      }
      const auto it = subscriptions_.find(static_cast<std::uint32_t>(s.get<std::uint64_t>()));
      if (it == subscriptions_.end()) {
        ignore("an unsubscribe of a subscription it does not have");
        continue;
      }
      --server_.subscribers[it->second];
      subscriptions_.erase(it);
    }
  }

  // Queues at `at` (the end by default).
  void push(Out out, std::ptrdiff_t at = -1) {
    const std::size_t bytes = out.payload->size() + (out.binary ? kHeaderBytes : 0);
    queued_bytes_ += bytes;
    server_.update([&](ServerStats& s) {
      s.queued_bytes += bytes;
      s.max_queued_bytes = std::max(s.max_queued_bytes, queued_bytes_);
    });
    if (at < 0 || at >= static_cast<std::ptrdiff_t>(queue_.size())) {
      queue_.push_back(std::move(out));
    } else {
      queue_.insert(queue_.begin() + at, std::move(out));
    }
    if (!writing_) write();
  }

  void write() {
    writing_ = true;
    current_ = std::move(queue_.front());
    queue_.pop_front();
    Out& out = *current_;
    ws_.binary(out.binary);
    auto done = [self = shared_from_this()](error_code ec, std::size_t) { self->on_write(ec); };
    if (out.binary) {
      const std::array<net::const_buffer, 2> buffers{net::buffer(out.header),
                                                     net::buffer(*out.payload)};
      ws_.async_write(buffers, std::move(done));
    } else {
      ws_.async_write(net::buffer(*out.payload), std::move(done));
    }
  }

  void on_write(error_code ec) {
    const Out& out = *current_;
    const std::size_t bytes = out.payload->size() + (out.binary ? kHeaderBytes : 0);
    queued_bytes_ -= bytes;
    server_.update([&](ServerStats& s) { s.queued_bytes -= bytes; });
    current_.reset();
    writing_ = false;
    if (ec) {
      if (ec != net::error::operation_aborted)
        server_.log(fmt::format("client {}: sending failed: {}", peer_, ec.message()));
      // The connection failed: drop what waits, the read handler ends the session.
      for (const Out& o : queue_) {
        const std::size_t b = o.payload->size() + (o.binary ? kHeaderBytes : 0);
        queued_bytes_ -= b;
        server_.update([&](ServerStats& s) { s.queued_bytes -= b; });
      }
      queue_.clear();
      return;
    }
    if (!queue_.empty()) write();
  }

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  ViewServer::Impl& server_;
  std::string peer_;
  bool registered_ = false;
  std::map<std::uint32_t, std::uint32_t> subscriptions_;  // id -> channel
  std::deque<Out> queue_;                                 // waiting
  std::optional<Out> current_;  // being written: its header stays where the write reads it
  std::size_t queued_bytes_ = 0;
  bool writing_ = false;
  LogLimit limit_;
};

namespace {

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket socket, ViewServer::Impl& server)
      : stream_(std::move(socket)), server_(server) {}

  void read() {
    parser_.emplace();
    parser_->header_limit(16u << 10);
    parser_->body_limit(16u << 10);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(
        stream_, buffer_, *parser_,
        [self = shared_from_this()](error_code ec, std::size_t) { self->on_read(ec); });
  }

 private:
  void on_read(error_code ec) {
    if (ec == http::error::end_of_stream) {
      stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
      return;
    }
    if (ec) return;  // a bad request or a timeout: the connection closes
    server_.update([](ServerStats& s) { ++s.http_requests; });
    http::request<http::string_body> req = parser_->release();
    if (websocket::is_upgrade(req)) {
      upgrade(std::move(req));
      return;
    }
    respond(req);
  }

  void upgrade(http::request<http::string_body> req) {
    if (!offers_subprotocol(req[http::field::sec_websocket_protocol])) {
      refuse(req, http::status::bad_request,
             fmt::format("this server speaks the WebSocket subprotocol {} only\n", kSubprotocol),
             "no foxglove.websocket.v1 subprotocol offered");
      return;
    }
    if (server_.reserved >= server_.options.max_clients) {
      refuse(req, http::status::service_unavailable,
             fmt::format("{} viewers are connected, the most this server takes\n",
                         server_.options.max_clients),
             fmt::format("{} clients connected already", server_.options.max_clients));
      return;
    }
    ++server_.reserved;
    stream_.expires_never();
    std::make_shared<WsSession>(stream_.release_socket(), server_)->start(std::move(req));
  }

  void refuse(const http::request<http::string_body>& req, http::status status, std::string body,
              std::string_view why) {
    server_.update([](ServerStats& s) { ++s.refused; });
    error_code ec;
    const tcp::endpoint e = stream_.socket().remote_endpoint(ec);
    server_.log(
        fmt::format("refused a client from {}: {}", ec ? "?" : e.address().to_string(), why));
    auto res = std::make_shared<http::response<http::string_body>>(status, req.version());
    res->set(http::field::content_type, "text/plain");
    res->body() = std::move(body);
    res->keep_alive(false);
    send(std::move(res));
  }

  void respond(const http::request<http::string_body>& req) {
    auto res = std::make_shared<http::response<http::string_body>>(http::status::ok, req.version());
    res->set(http::field::server, server_.options.name);
    res->keep_alive(req.keep_alive());
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      res->result(http::status::method_not_allowed);
      res->set(http::field::content_type, "text/plain");
      res->body() = "GET only\n";
    } else {
      std::string path(req.target().substr(0, req.target().find('?')));
      if (path == "/") path = "/index.html";
      const auto it = server_.options.assets.find(path);
      if (it == server_.options.assets.end()) {
        res->result(http::status::not_found);
        res->set(http::field::content_type, "text/plain");
        res->body() = fmt::format("{} is not here; the viewer is at /\n", path.substr(0, 200));
      } else {
        res->set(http::field::content_type, it->second.content_type);
        res->set(http::field::cache_control, "no-cache");
        if (req.method() == http::verb::get) res->body() = std::string(it->second.bytes);
      }
    }
    res->prepare_payload();
    send(std::move(res));
  }

  void send(std::shared_ptr<http::response<http::string_body>> res) {
    http::async_write(stream_, *res, [self = shared_from_this(), res](error_code ec, std::size_t) {
      if (ec) return;
      if (res->need_eof()) {
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
        return;
      }
      self->read();
    });
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  ViewServer::Impl& server_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

}  // namespace

void ViewServer::Impl::accept() {
  acceptor->async_accept(net::make_strand(*io), [this](error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec != net::error::operation_aborted) {
        log(fmt::format("accept failed: {}", ec.message()));
        accept();
      }
      return;
    }
    std::make_shared<HttpSession>(std::move(socket), *this)->read();
    accept();
  });
}

ViewServer::ViewServer(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}

ViewServer::~ViewServer() {
  if (impl_->thread.joinable()) {
    net::post(*impl_->io, [this] {
      error_code ec;
      impl_->acceptor->close(ec);
      for (WsSession* s : impl_->sessions) s->abort();
    });
    impl_->io->stop();
    impl_->thread.join();
  }
  // Handlers still queued hold sessions, whose destructors use the server: destroy them first.
  impl_->acceptor.reset();
  impl_->io.reset();
}

std::uint32_t ViewServer::add_channel(Channel channel) {
  if (impl_->thread.joinable()) throw std::logic_error("ViewServer::add_channel after start()");
  impl_->channels.push_back(std::move(channel));
  return static_cast<std::uint32_t>(impl_->channels.size() - 1);
}

void ViewServer::start() {
  Impl& m = *impl_;
  m.last.assign(m.channels.size(), nullptr);
  m.subscribers = std::make_unique<std::atomic<int>[]>(m.channels.size());
  nlohmann::json channels = nlohmann::json::array();
  for (std::size_t i = 0; i < m.channels.size(); ++i) {
    const Channel& c = m.channels[i];
    channels.push_back({{"id", i},
                        {"topic", c.topic},
                        {"encoding", c.encoding},
                        {"schemaName", c.schema_name},
                        {"schema", c.schema},
                        {"schemaEncoding", c.schema_encoding}});
  }
  m.advertise = std::make_shared<const std::string>(
      nlohmann::json{{"op", "advertise"}, {"channels", channels}}.dump());
  m.server_info = std::make_shared<const std::string>(nlohmann::json{
      {"op", "serverInfo"},
      {"name", m.options.name},
      {"capabilities", nlohmann::json::array()},
      {"supportedEncodings", nlohmann::json::array()},
      {"metadata", nlohmann::json::object()},
      {"sessionId", std::to_string(std::chrono::system_clock::now().time_since_epoch().count())}}
                                                          .dump());

  m.io.emplace(1);
  m.acceptor.emplace(*m.io);
  error_code ec;
  const net::ip::address address = net::ip::make_address(m.options.host, ec);
  if (ec) {
    throw std::runtime_error(
        fmt::format("viewer: '{}' is not an IP address to bind to", m.options.host));
  }
  const tcp::endpoint endpoint(address, m.options.port);
  m.acceptor->open(endpoint.protocol(), ec);
  if (!ec) m.acceptor->set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) m.acceptor->bind(endpoint, ec);
  if (!ec) m.acceptor->listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    throw std::runtime_error(fmt::format("viewer: cannot listen on {}:{}: {}", m.options.host,
                                         m.options.port, ec.message()));
  }
  port_ = m.acceptor->local_endpoint().port();
  m.accept();
  m.thread = std::thread([&m] {
    lower_thread_priority();
    m.io->run();
  });
}

void ViewServer::publish(std::uint32_t channel, std::shared_ptr<const std::string> payload,
                         std::uint64_t receive_time_ns) {
  if (!impl_->thread.joinable() || channel >= impl_->channels.size()) return;
  impl_->update([](ServerStats& s) { ++s.published; });
  net::post(*impl_->io, [this, channel, payload = std::move(payload), receive_time_ns] {
    if (impl_->channels[channel].latched) impl_->last[channel] = payload;
    for (WsSession* s : impl_->sessions) s->deliver(channel, payload, receive_time_ns);
  });
}

bool ViewServer::subscribed(std::uint32_t channel) const {
  return impl_->subscribers && channel < impl_->channels.size() &&
         impl_->subscribers[channel].load() > 0;
}

ServerStats ViewServer::stats() const {
  const std::lock_guard lock(impl_->stats_mutex);
  return impl_->stats;
}

void lower_thread_priority(int nice) {
  const auto tid = static_cast<id_t>(::syscall(SYS_gettid));
  errno = 0;
  const int now = ::getpriority(PRIO_PROCESS, tid);
  if (errno == 0) (void)::setpriority(PRIO_PROCESS, tid, std::min(now + nice, 19));
}

std::pair<std::string, std::uint16_t> parse_address(std::string_view text) {
  std::string host = "127.0.0.1";
  std::string_view port = text;
  const std::size_t colon = text.rfind(':');
  if (colon != std::string_view::npos) {
    if (colon > 0) host = std::string(text.substr(0, colon));
    port = text.substr(colon + 1);
  }
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  unsigned value = 0;
  const auto [end, err] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (port.empty() || err != std::errc() || end != port.data() + port.size() || value > 65535) {
    throw std::invalid_argument(
        fmt::format("--view: '{}' is not HOST:PORT (e.g. 127.0.0.1:8765)", text));
  }
  return {host, static_cast<std::uint16_t>(value)};
}

}  // namespace sc::view
