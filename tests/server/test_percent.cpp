// Percent-encoding (server/http/percent.hpp): the one decoder, with known answers, malformed
// sequences and '+' included; and the one escape a target's bytes are shown with.

#include "http/percent.hpp"

#include <catch2/catch.hpp>
#include <string>

#include "http/http_message.hpp"

using sindyrl::HexDigitValue;
using sindyrl::PercentDecode;

TEST_CASE("percent: the hex digits of either case, and nothing else") {
  CHECK(HexDigitValue('0') == 0);
  CHECK(HexDigitValue('9') == 9);
  CHECK(HexDigitValue('a') == 10);
  CHECK(HexDigitValue('F') == 15);
  for (const char c : std::string("gG/:@`\0 %+", 10)) CHECK(HexDigitValue(c) == -1);
}

TEST_CASE("percent: decoding, known answers") {
  struct Case {
    std::string in;
    std::string path;   // plus_is_space false (a path segment)
    std::string query;  // plus_is_space true (a query name or value)
  };
  const Case cases[] = {
      {"", "", ""},
      {"abc", "abc", "abc"},
      {"a%20b", "a b", "a b"},
      {"%2F", "/", "/"},
      {"%2f", "/", "/"},
      {"%41%42", "AB", "AB"},
      {"%00", std::string(1, '\0'), std::string(1, '\0')},
      {"%ff%FF", "\xff\xff", "\xff\xff"},
      {"%25", "%", "%"},
      {"%2541", "%41", "%41"},  // decoded once, not twice
      // '+': a space only in a query; "%2B" is a '+' in both.
      {"a+b", "a+b", "a b"},
      {"++", "++", "  "},
      {"%2B", "+", "+"},
      {"%2b+", "++", "+ "},
      // Malformed sequences stay as they are.
      {"%", "%", "%"},
      {"abc%", "abc%", "abc%"},
      {"%4", "%4", "%4"},
      {"a%4", "a%4", "a%4"},
      {"%zz", "%zz", "%zz"},
      {"%4g", "%4g", "%4g"},
      {"%g4", "%g4", "%g4"},
      {"% 41", "% 41", "% 41"},
      {"%%41", "%A", "%A"},
      {"%41%", "A%", "A%"},
      {"%+41", "%+41", "% 41"},
      {"%4+1", "%4+1", "%4 1"},
  };
  for (const Case& c : cases) {
    INFO("input '" << c.in << "'");
    CHECK(PercentDecode(c.in, false) == c.path);
    CHECK(PercentDecode(c.in, true) == c.query);
  }
}

TEST_CASE("percent: a query is split, then each name and value decoded") {
  const auto q = sindyrl::ParseQuery("a=1&b=%20&c&&d=x+y%2By&e%3D=%26");
  CHECK(q.size() == 5);
  CHECK(q.find("a")->second == "1");
  CHECK(q.find("b")->second == " ");
  CHECK(q.find("c")->second.empty());
  CHECK(q.find("d")->second == "x y+y");
  CHECK(q.find("e=")->second == "&");
}

TEST_CASE("percent: a byte outside printable ASCII is shown as %XX, upper case") {
  CHECK(sindyrl::Shown(std::string(1, '\0')) == "%00");
  CHECK(sindyrl::Shown("\x01") == "%01");
  CHECK(sindyrl::Shown("a\nb") == "a%0Ab");
  CHECK(sindyrl::Shown("\x7f") == "%7F");
  CHECK(sindyrl::Shown("\xff") == "%FF");
  CHECK(sindyrl::Shown("%41 +") == "%41 +");  // printable bytes, a '%' too, as they are
}
