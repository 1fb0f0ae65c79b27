#pragma once
// POST .../transitions on the hot path: simdjson's DOM parser (runtime ISA dispatch), read
// straight into the transitions, without nlohmann's DOM and its second pass. It accepts only
// what the general path (ParseJsonBody, then ParseTransitionsRequest) would accept and
// produces the same values bit for bit; on anything else (a syntax error, an unknown or
// repeated key, a wrong length or type, a non-finite number, −0.0) it returns nothing and the
// caller runs the general path, which produces the exact error it always has. So errors,
// their messages and field paths cannot differ.

#include <optional>
#include <string_view>

#include "codec/request_codec.hpp"

namespace sindyrl {

std::optional<TransitionsRequest> FastParseTransitions(std::string_view body,
                                                       const SessionConfig& config);

}  // namespace sindyrl
