// ShownText: the one way messages echo client text (core/error.hpp).

#include <catch2/catch.hpp>
#include <string>

#include "core/error.hpp"

using sindyrl::Notation;
using sindyrl::ShownText;

TEST_CASE("ShownText escapes control characters so a message stays whole", "[error]") {
  const std::string nul("c\0d", 3);
  CHECK(ShownText(nul) == "c\\u0000d");
  CHECK(ShownText(nul, 64, Notation::kPercent) == "c%00d");
  CHECK(ShownText("a\n\t\x1f\x7f") == "a\\u000A\\u0009\\u001F\\u007F");
  // UTF-8 is kept in JSON notation, and percent-encoded like any byte in the other.
  CHECK(ShownText("θ é") == "θ é");
  CHECK(ShownText("\né\x7f", 64, Notation::kPercent) == "%0A%C3%A9%7F");
  CHECK(ShownText("") == "");
}

TEST_CASE("ShownText cuts at max characters without splitting an escape or a character",
          "[error]") {
  CHECK(ShownText(std::string(64, 'a')) == std::string(64, 'a'));
  CHECK(ShownText(std::string(200, 'a')) == std::string(61, 'a') + "...");
  CHECK(ShownText(std::string(20, '\0'), 20) == "\\u0000\\u0000...");
  CHECK(ShownText(std::string(20, '\0'), 20, Notation::kPercent) == "%00%00%00%00%00...");
  std::string thetas;
  for (int i = 0; i < 10; ++i) thetas += "θ";  // two bytes each
  CHECK(ShownText(thetas, 10) == "θθθ...");
  CHECK(ShownText(thetas, 20) == thetas);
  CHECK(ShownText(std::string(500, 'x'), sindyrl::kShownName).size() == sindyrl::kShownName);
}
