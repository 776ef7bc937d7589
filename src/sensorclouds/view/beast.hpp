// Boost.Beast and Boost.Asio as the viewer uses them (and their names, in sc::view::wire): Beast's
// string_view is std::string_view, and <utility> comes first (Boost.Asio 1.74 uses std::exchange
// without including it).
#pragma once

// clang-format off
#ifndef BOOST_BEAST_USE_STD_STRING_VIEW
#define BOOST_BEAST_USE_STD_STRING_VIEW
#endif
#include <utility>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
// clang-format on

#include <string_view>

namespace sc::view::wire {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using beast::error_code;

/// The Foxglove WebSocket protocol's subprotocol name.
constexpr std::string_view kSubprotocol = "foxglove.websocket.v1";

}  // namespace sc::view::wire
