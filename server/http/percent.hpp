#pragma once
// Percent-encoding (RFC 3986 §2.1) as the HTTP layer reads it: the one decoder of "%XX", used
// for the query (with '+' as a space, as forms send it) and for each path segment (without).
// Writing a byte as %XX is core's ShownText with Notation::kPercent (Shown() in
// http_message.hpp): that is how a message or log line shows a target's bytes.

#include <string>
#include <string_view>

namespace sindyrl {

// The value of a hex digit (either case), or -1 for any other character.
int HexDigitValue(char c);

// Every "%XX" with two hex digits decoded to its byte; with plus_is_space also '+' → ' '. A
// '%' not followed by two hex digits stays as it is ("%4g", a trailing "%"): the parser refuses
// such a target, so only text that did not come through it can hold one.
std::string PercentDecode(std::string_view text, bool plus_is_space);

}  // namespace sindyrl
