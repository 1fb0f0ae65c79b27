// Response bytes (server/http/response_writer.hpp): the head's framing fields and the chunked
// writer of streamed answers.

#include "http/response_writer.hpp"

#include <catch2/catch.hpp>
#include <regex>
#include <string>

using sindyrl::FramedSink;
using sindyrl::HttpResponse;
using sindyrl::ResponseFraming;

TEST_CASE("a response head says the body's length and whether the connection stays",
          "[http][writer]") {
  HttpResponse r = sindyrl::ErrorResponse(404, "not_found", "no session 'x'");
  r.headers.emplace_back("X-Evil", "a\r\nSet-Cookie: b");
  ResponseFraming f;
  f.keep_alive = true;
  f.keep_alive_timeout = 5;
  f.keep_alive_left = 999;
  f.date = sindyrl::HttpDate();
  const std::string head = sindyrl::FormatResponseHead(r, f);
  INFO(head);
  CHECK(head.rfind("HTTP/1.1 404 Not Found\r\n", 0) == 0);
  CHECK(head.find("\r\nContent-Length: " + std::to_string(r.body.size()) + "\r\n") !=
        std::string::npos);
  CHECK(head.find("\r\nContent-Type: application/json\r\n") != std::string::npos);
  CHECK(head.find("\r\nKeep-Alive: timeout=5, max=999\r\n") != std::string::npos);
  CHECK(head.find("Connection") == std::string::npos);
  CHECK(head.find("\r\nX-Evil: a  Set-Cookie: b\r\n") != std::string::npos);  // not split
  CHECK(std::regex_search(head, std::regex("\r\nDate: [A-Z][a-z]{2}, [0-9]{2} [A-Z][a-z]{2} "
                                           "[0-9]{4} [0-9]{2}:[0-9]{2}:[0-9]{2} GMT\r\n")));
  CHECK(head.size() >= 4);
  CHECK(head.substr(head.size() - 4) == "\r\n\r\n");
  CHECK(r.body == "{\"error\":{\"code\":\"not_found\",\"message\":\"no session 'x'\"}}\n");

  f.keep_alive = false;
  CHECK(sindyrl::FormatResponseHead(r, f).find("\r\nConnection: close\r\n") != std::string::npos);
  f.keep_alive = true;
  f.minor_version = 0;
  CHECK(sindyrl::FormatResponseHead(r, f).find("\r\nConnection: keep-alive\r\n") !=
        std::string::npos);

  HttpResponse empty;
  empty.status = 204;
  CHECK(sindyrl::FormatResponseHead(empty, f).find("Content-Length") == std::string::npos);
  HttpResponse streamed;
  streamed.stream = [](sindyrl::StreamSink&) {};
  f.minor_version = 1;
  const std::string s = sindyrl::FormatResponseHead(streamed, f);
  CHECK(s.find("\r\nTransfer-Encoding: chunked\r\n") != std::string::npos);
  CHECK(s.find("Content-Length") == std::string::npos);
}

TEST_CASE("a streamed body is written as chunks until the client goes", "[http][writer]") {
  std::string wire;
  bool open = true;
  int writes = 0;
  FramedSink sink(
      true,
      [&](std::string_view data) {
        ++writes;
        wire.append(data);
        return true;
      },
      [&] { return open; });
  CHECK(sink.Open());
  CHECK(sink.Write("event: a\n\n"));
  CHECK(sink.Write(""));  // nothing: an empty chunk would end the body
  CHECK(sink.Write(std::string(300, 'x')));
  CHECK(sink.Finish());
  CHECK(wire == "a\r\nevent: a\n\n\r\n12c\r\n" + std::string(300, 'x') + "\r\n0\r\n\r\n");
  CHECK(writes == 3);

  // The client went: writes fail, the producer is told, and no last chunk follows.
  std::string wire2;
  FramedSink gone(
      true,
      [&](std::string_view data) {
        wire2.append(data);
        return true;
      },
      [&] { return open; });
  CHECK(gone.Write("a"));
  open = false;
  CHECK(!gone.Open());
  CHECK(!gone.Write("b"));
  CHECK(!gone.Finish());
  CHECK(wire2 == "1\r\na\r\n");

  // A failed write ends the stream too; HTTP/1.0 gets the bytes as they are.
  std::string wire3;
  open = true;
  int budget = 1;
  FramedSink raw(
      false,
      [&](std::string_view data) {
        if (budget-- <= 0) return false;
        wire3.append(data);
        return true;
      },
      [&] { return open; });
  CHECK(raw.Write("abc"));
  CHECK(!raw.Write("def"));
  CHECK(!raw.Open());
  CHECK(wire3 == "abc");
}
