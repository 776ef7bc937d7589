// The viewer's server against our Foxglove client (view/client.hpp) and plain HTTP: the page,
// the protocol (advertise, subscribe, message frames to subscribers only, latched channels,
// unsubscribe), and what a misbehaving client gets: refused beyond the limit or without the
// subprotocol, ignored for garbage and unknown operations, disconnected for a huge message,
// frames dropped (not memory grown) when it stops reading.
#include "sensorclouds/view/server.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <thread>

#include "sensorclouds/view/beast.hpp"
#include "sensorclouds/view/client.hpp"
#include "sensorclouds/view/messages.hpp"
#include "view/base64_decode.hpp"
#include "view/eventually.hpp"

namespace sc::view {
namespace {

using test::eventually;

namespace http = boost::beast::http;

std::shared_ptr<const std::string> text(std::string s) {
  return std::make_shared<const std::string>(std::move(s));
}

struct Served {
  explicit Served(ServerOptions o = {}, bool latest_a = false) {
    o.host = "127.0.0.1";
    o.port = 0;
    if (o.assets.empty()) o.assets = {{"/index.html", {"text/html", "<p>page</p>"}}};
    o.log = [](std::string_view) {};
    server = std::make_unique<ViewServer>(std::move(o));
    a = server->add_channel(
        {"/a", "json", "a.Type", R"({"type":"object"})", "jsonschema", false, latest_a});
    b = server->add_channel({"/b", "json", "b.Type", R"({"type":"object"})", "jsonschema", false});
    latched = server->add_channel({"/latched", "json", "c.Type", "{}", "jsonschema", true});
    server->start();
  }
  std::uint16_t port() const { return server->port(); }
  std::unique_ptr<ViewServer> server;
  std::uint32_t a = 0, b = 0, latched = 0;
};

// One HTTP request; returns (status, body).
std::pair<int, std::string> request(std::uint16_t port, http::verb verb,
                                    const std::string& target) {
  boost::asio::io_context io;
  boost::beast::tcp_stream stream(io);
  boost::asio::ip::tcp::resolver resolver(io);
  stream.connect(resolver.resolve("127.0.0.1", std::to_string(port)));
  http::request<http::string_body> req(verb, target, 11);
  req.set(http::field::host, "127.0.0.1");
  http::write(stream, req);
  boost::beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(stream, buffer, res);
  return {res.result_int(), res.body()};
}

TEST(ViewServer, ServesItsPagesAndNothingElse) {
  Served s;
  EXPECT_EQ(request(s.port(), http::verb::get, "/"),
            std::make_pair(200, std::string("<p>page</p>")));
  EXPECT_EQ(request(s.port(), http::verb::get, "/index.html?x=1").first, 200);
  EXPECT_EQ(request(s.port(), http::verb::get, "/../etc/passwd").first, 404);
  EXPECT_EQ(request(s.port(), http::verb::post, "/").first, 405);
  EXPECT_EQ(s.server->stats().http_requests, 4u);
}

TEST(ViewServer, AdvertisesItsChannelsAndDeliversToSubscribersOnly) {
  Served s;
  ViewClient only_a("127.0.0.1", s.port());
  ViewClient none("127.0.0.1", s.port());
  EXPECT_EQ(only_a.server_name(), "sensorclouds");
  const std::vector<ClientChannel> channels = only_a.channels();
  ASSERT_EQ(channels.size(), 3u);
  EXPECT_EQ(channels[0].topic, "/a");
  EXPECT_EQ(channels[0].schema_name, "a.Type");
  EXPECT_EQ(channels[0].schema, R"({"type":"object"})");
  EXPECT_EQ(channels[0].schema_encoding, "jsonschema");
  only_a.subscribe(7, s.a);
  ASSERT_TRUE(eventually([&] { return s.server->subscribed(s.a); }));
  EXPECT_FALSE(s.server->subscribed(s.b));
  for (int i = 0; i < 5; ++i) {
    s.server->publish(s.a, text(R"({"n":)" + std::to_string(i) + "}"), 1000);
    s.server->publish(s.b, text(R"({"b":1})"), 1000);
  }
  ASSERT_TRUE(eventually([&] { return only_a.counts().messages["/a"] == 5; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const ClientCounts c = only_a.counts();
  EXPECT_EQ(c.messages.count("/b"), 0u);
  EXPECT_EQ(c.unknown_subscription, 0u);
  EXPECT_EQ(only_a.last("/a"), R"({"n":4})");
  EXPECT_TRUE(none.counts().messages.empty());
  EXPECT_EQ(s.server->stats().sent, 5u);

  // Unsubscribed, it gets nothing more.
  only_a.send_text(R"({"op":"unsubscribe","subscriptionIds":[7]})");
  ASSERT_TRUE(eventually([&] { return !s.server->subscribed(s.a); }));
  s.server->publish(s.a, text("{}"), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(only_a.counts().messages["/a"], 5u);
}

TEST(ViewServer, ALatchedChannelReachesALateSubscriberAtOnce) {
  Served s;
  s.server->publish(s.latched, text(R"({"world":1})"), 0);
  s.server->publish(s.latched, text(R"({"world":2})"), 0);
  ViewClient late("127.0.0.1", s.port());
  late.subscribe(1, s.latched);
  ASSERT_TRUE(eventually([&] { return late.counts().messages["/latched"] == 1; }));
  EXPECT_EQ(late.last("/latched"), R"({"world":2})");
}

TEST(ViewServer, RefusesClientsBeyondItsLimitAndThoseWithoutTheSubprotocol) {
  ServerOptions o;
  o.max_clients = 2;
  Served s(o);
  EXPECT_EQ(handshake_status("127.0.0.1", s.port(), false), 400);
  {
    ViewClient one("127.0.0.1", s.port());
    ViewClient two("127.0.0.1", s.port());
    EXPECT_EQ(handshake_status("127.0.0.1", s.port(), true), 503);
    EXPECT_THROW(ViewClient("127.0.0.1", s.port()), std::runtime_error);
    EXPECT_EQ(s.server->stats().clients, 2u);
  }
  ASSERT_TRUE(eventually([&] { return s.server->stats().clients == 0; }));
  ViewClient again("127.0.0.1", s.port());
  EXPECT_EQ(s.server->stats().refused, 3u);
  EXPECT_EQ(s.server->stats().accepted, 3u);
}

TEST(ViewServer, IgnoresGarbageAndUnknownOperationsAndGoesOn) {
  Served s;
  ViewClient bad("127.0.0.1", s.port());
  ViewClient good("127.0.0.1", s.port());
  good.subscribe(1, s.a);
  const std::vector<std::string> garbage = {
      "not json at all",
      "[1, 2, 3]",
      R"({"no_op": true})",
      R"({"op": 5})",
      R"({"op": "advertise", "channels": [{"id": 1, "topic": "/x"}]})",
      R"({"op": "getParameters", "parameterNames": []})",
      R"({"op": "subscribe", "subscriptions": "all"})",
      R"({"op": "subscribe", "subscriptions": [{"id": -1, "channelId": 0}]})",
      R"({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 999}]})",
      R"({"op": "subscribe", "subscriptions": [{"id": 1.5, "channelId": 0}]})",
      R"({"op": "unsubscribe", "subscriptionIds": [42]})",
      R"({"op": "unsubscribe", "subscriptionIds": "x"})",
  };
  for (const std::string& g : garbage) bad.send_text(g);
  bad.send_binary(std::string("\x02\x00\x00\x00\x01", 5));  // a client message frame
  const std::uint64_t expected = garbage.size() + 1;
  ASSERT_TRUE(eventually([&] { return s.server->stats().ignored == expected; }))
      << s.server->stats().ignored;
  EXPECT_FALSE(bad.closed());
  // Rate-limited (one a second), and on its way back to the client when the count is done.
  EXPECT_TRUE(eventually([&] { return bad.counts().status_messages >= 1; }));
  EXPECT_FALSE(s.server->subscribed(s.b));
  // Both still served: the bad client after a valid subscription, the good one all along.
  bad.subscribe(3, s.a);
  ASSERT_TRUE(eventually([&] {
    s.server->publish(s.a, text("{}"), 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return bad.counts().messages["/a"] >= 1;
  }));
  ASSERT_TRUE(eventually([&] { return good.counts().messages["/a"] >= 1; }));
}

TEST(ViewServer, ClosesAConnectionWhoseTextIsNotUtf8AndServesTheOthers) {
  Served s;
  ViewClient bad("127.0.0.1", s.port());
  ViewClient good("127.0.0.1", s.port());
  good.subscribe(1, s.a);
  bad.send_text(std::string("\xff\xfe\x00\x01", 4));
  ASSERT_TRUE(eventually([&] { return bad.closed(); }));
  EXPECT_EQ(bad.close_code(), 1007);  // invalid frame payload data, as RFC 6455 asks
  ASSERT_TRUE(eventually([&] {
    s.server->publish(s.a, text("{}"), 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return good.counts().messages["/a"] >= 1;
  }));
}

TEST(ViewServer, DisconnectsAClientSendingAHugeMessage) {
  ServerOptions o;
  o.max_message_bytes = 64u << 10;
  Served s(o);
  ViewClient huge("127.0.0.1", s.port());
  ViewClient good("127.0.0.1", s.port());
  good.subscribe(1, s.a);
  huge.send_text(std::string(1u << 20, 'x'));
  ASSERT_TRUE(eventually([&] { return huge.closed(); }));
  // 1009 (message too big) when the close frame arrives; 0 when the socket closes under the rest
  // of the megabyte still being sent. The server's count says why it closed.
  EXPECT_TRUE(huge.close_code() == 1009 || huge.close_code() == 0) << huge.close_code();
  EXPECT_EQ(s.server->stats().closed_too_big, 1u);
  ASSERT_TRUE(eventually([&] { return s.server->stats().clients == 1; }));
  s.server->publish(s.a, text("{}"), 0);
  ASSERT_TRUE(eventually([&] { return good.counts().messages["/a"] == 1; }));
}

// A stalled subscriber and a reading one, 400 frames of 256 KiB (100 MiB) published one after
// the other (each once the reader has the one before).
void stalled_client(bool latest_only) {
  ServerOptions o;
  o.max_queued_bytes = 1u << 20;
  Served s(o, latest_only);
  ViewClient stalled("127.0.0.1", s.port());
  ViewClient reader("127.0.0.1", s.port());
  stalled.subscribe(1, s.a);
  reader.subscribe(1, s.a);
  ASSERT_TRUE(eventually([&] { return s.server->subscribed(s.a); }));
  stalled.pause(true);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const auto payload = text(std::string(256u << 10, 'p'));
  const std::size_t frame = payload->size() + 13;
  constexpr int kMessages = 400;
  for (int i = 1; i <= kMessages; ++i) {
    s.server->publish(s.a, payload, 0);
    ASSERT_TRUE(eventually([&] { return reader.counts().messages["/a"] == std::uint64_t(i); }))
        << "the reading client got " << reader.counts().messages["/a"] << " of " << i;
    ASSERT_LE(s.server->stats().queued_bytes, o.max_queued_bytes + frame);
  }
  const ServerStats st = s.server->stats();
  if (latest_only) {
    // One frame being written and the newest one waiting: the older ones were replaced.
    EXPECT_LE(st.max_queued_bytes, 2 * frame);
  } else {
    EXPECT_LE(st.max_queued_bytes, o.max_queued_bytes);
  }
  EXPECT_GT(st.dropped, std::uint64_t{kMessages} / 2);
  // Reading again, it gets what was not dropped (what the kernel's buffers took and what the
  // server queued) and then every new frame.
  stalled.pause(false);
  const std::uint64_t kept = kMessages - st.dropped;
  ASSERT_TRUE(eventually([&] { return stalled.counts().messages["/a"] == kept; }))
      << stalled.counts().messages["/a"] << " of " << kept;
  s.server->publish(s.a, payload, 0);
  ASSERT_TRUE(eventually([&] { return stalled.counts().messages["/a"] == kept + 1; }));
  EXPECT_FALSE(stalled.closed());
}

TEST(ViewServer, AClientThatStopsReadingLosesFramesNotTheServersMemory) {
  stalled_client(false);
}

TEST(ViewServer, OnALatestOnlyChannelAStalledClientKeepsOnlyTheNewestFrame) {
  stalled_client(true);
}

TEST(ViewServer, KeepAllMessagesOvertakeWaitingLatestOnlyOnes) {
  ServerOptions o;
  Served s(o, true);  // /a latest-only (a cloud), /b keeps every message (the state)
  ViewClient slow("127.0.0.1", s.port());
  slow.subscribe(1, s.a);
  slow.subscribe(2, s.b);
  ASSERT_TRUE(eventually([&] { return s.server->subscribed(s.a) && s.server->subscribed(s.b); }));
  slow.pause(true);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const auto cloud = text(std::string(4u << 20, 'c'));  // more than the socket buffers take
  for (int i = 0; i < 3; ++i) s.server->publish(s.a, cloud, 0);
  for (int i = 0; i < 20; ++i)
    s.server->publish(s.b, text(R"({"state":)" + std::to_string(i) + "}"), 0);
  ASSERT_TRUE(eventually([&] { return s.server->stats().sent == 23; }));
  slow.pause(false);
  ASSERT_TRUE(eventually([&] { return slow.counts().messages["/b"] == 20; }));
  EXPECT_EQ(slow.last("/b"), R"({"state":19})");
  // Of the clouds, the one being written and the newest reached it; the middle one was replaced.
  ASSERT_TRUE(eventually([&] { return slow.counts().messages["/a"] == 2; }));
  EXPECT_EQ(s.server->stats().dropped, 1u);
  // In arrival order: the cloud being written, every state, then the newest cloud.
  const std::vector<std::string> order = slow.counts().arrivals;
  ASSERT_EQ(order.size(), 22u);
  EXPECT_EQ(order.front(), "/a");
  EXPECT_EQ(order.back(), "/a");
  EXPECT_EQ(std::count(order.begin() + 1, order.end() - 1, "/b"), 20);
}

TEST(ParseAddress, TakesHostAndPortOrPortAlone) {
  EXPECT_EQ(parse_address("127.0.0.1:8765"),
            std::make_pair(std::string("127.0.0.1"), std::uint16_t{8765}));
  EXPECT_EQ(parse_address("0.0.0.0:80"), std::make_pair(std::string("0.0.0.0"), std::uint16_t{80}));
  EXPECT_EQ(parse_address("9000"), std::make_pair(std::string("127.0.0.1"), std::uint16_t{9000}));
  EXPECT_EQ(parse_address(":0"), std::make_pair(std::string("127.0.0.1"), std::uint16_t{0}));
  EXPECT_EQ(parse_address("[::1]:8765"), std::make_pair(std::string("::1"), std::uint16_t{8765}));
  for (const char* bad : {"", "host:", "1.2.3.4:65536", "1.2.3.4:http", "1.2.3.4:80x", "-1"})
    EXPECT_THROW(parse_address(bad), std::invalid_argument) << bad;
  ServerOptions o;
  o.host = "no.such.host";
  o.log = [](std::string_view) {};
  ViewServer server(o);
  EXPECT_THROW(server.start(), std::runtime_error);
}

TEST(Base64, MatchesRfc4648AndRoundTrips) {
  const std::pair<const char*, const char*> vectors[] = {{"", ""},
                                                         {"f", "Zg=="},
                                                         {"fo", "Zm8="},
                                                         {"foo", "Zm9v"},
                                                         {"foob", "Zm9vYg=="},
                                                         {"fooba", "Zm9vYmE="},
                                                         {"foobar", "Zm9vYmFy"}};
  for (const auto& [in, out] : vectors) {
    std::string s;
    append_base64(s, std::as_bytes(std::span(in, std::strlen(in))));
    EXPECT_EQ(s, out) << in;
  }
  std::mt19937 rng(5);
  for (int n = 0; n < 200; ++n) {
    std::string bytes(static_cast<std::size_t>(n * 7 % 1031), '\0');
    for (char& c : bytes) c = static_cast<char>(rng() & 0xff);
    std::string s;
    append_base64(s, std::as_bytes(std::span(bytes)));
    EXPECT_EQ(s.size(), (bytes.size() + 2) / 3 * 4);
    EXPECT_EQ(test::decode_base64(s), bytes);
  }
}

}  // namespace
}  // namespace sc::view
