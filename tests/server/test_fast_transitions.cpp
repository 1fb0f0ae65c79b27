// The hot transitions parser (simdjson) against the general one (nlohmann, then the request
// codec): it accepts only what the general one accepts, with the same bits, and leaves every
// other body to it, so errors cannot differ. The fuzzer checks the same on its inputs
// (tests/fuzz/harness.cpp).

#include <catch2/catch.hpp>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "codec/fast_transitions.hpp"
#include "codec/json_body.hpp"
#include "codec/request_codec.hpp"
#include "codec/session_config_codec.hpp"

namespace sindyrl {
namespace {

using nlohmann::json;

SessionConfig Pendulum() {
  std::ifstream in(std::string(SINDYRL_SOURCE_DIR) + "/api/examples/pendulum_session.json");
  REQUIRE(in);
  std::stringstream text;
  text << in.rdbuf();
  return ParseSessionConfig(json::parse(text.str()), ConfigSource::kRequest);
}

bool SameBits(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
}

// The fast parser's answer equals the general one's, bit for bit.
void CheckSame(const std::string& body, const SessionConfig& c) {
  INFO(body);
  const std::optional<TransitionsRequest> fast = FastParseTransitions(body, c);
  REQUIRE(fast);
  const TransitionsRequest general = ParseTransitionsRequest(ParseJsonBody(body, false), c);
  REQUIRE(fast->batch.size() == general.batch.size());
  CHECK(fast->has_t == general.has_t);
  for (size_t i = 0; i < general.batch.size(); ++i) {
    CHECK(SameBits(fast->batch[i].x, general.batch[i].x));
    CHECK(SameBits(fast->batch[i].u, general.batch[i].u));
    CHECK(SameBits(fast->batch[i].x_next, general.batch[i].x_next));
    CHECK(std::memcmp(&fast->batch[i].t, &general.batch[i].t, sizeof(double)) == 0);
  }
}

TEST_CASE("fast transitions: plain bodies give the general parser's bits", "[fast]") {
  const SessionConfig c = Pendulum();
  CheckSame(R"({"transitions":[{"x":[1,0,0],"u":[0.5],"x_next":[0.99,0.01,0.2]}]})", c);
  CheckSame(R"( {"transitions": [ {"t": 0.25, "x_next": [1e0, -2.5E-3, 3], "u": [-4],
               "x": [0.1, 0.2, 0.3]}, {"x":[0,0,0],"u":[0],"x_next":[0,0,0]} ] } )",
            c);
  // Number tokens where an integer and a double path could round apart.
  for (const char* n :
       {"-0", "0", "1", "123456789012345678", "9007199254740993", "-9223372036854775808",
        "18446744073709551615", "0.1", "1e-300", "5e-324", "2.2250738585072014e-308",
        "1.7976931348623157e308", "3.141592653589793238462643383279"}) {
    const std::string v = n;
    CheckSame(R"({"transitions":[{"x":[)" + v + "," + v + "," + v + R"(],"u":[)" + v +
                  R"(],"x_next":[)" + v + ",1,2" + R"(],"t":)" + v + "}]}",
              c);
  }
  // An escaped key is the key.
  CheckSame(R"({"transitions":[{"\u0078":[1,2,3],"u":[1],"x_next":[1,2,3]}]})", c);
}

TEST_CASE("fast transitions: anything unusual is left to the general parser", "[fast]") {
  const SessionConfig c = Pendulum();
  const std::string ok = R"({"x":[1,0,0],"u":[0.5],"x_next":[1,0,0]})";
  for (const std::string& body : {
           std::string(""),
           std::string("{}"),
           std::string(R"({"transitions":[]})"),
           R"({"transitions":[)" + ok + "]} trailing",
           R"({"transitions":[)" + ok + "]",
           R"({"transitions":[)" + ok + R"(],"transitions":[)" + ok + "]}",
           R"({"transitions":[)" + ok + R"(],"extra":1})",
           std::string(R"({"transitions":[{"x":[1,0,0],"x":[1,0,0],"u":[0.5],"x_next":[1,0,0]}]})"),
           std::string(R"({"transitions":[{"x":[1,0],"u":[0.5],"x_next":[1,0,0]}]})"),
           std::string(R"({"transitions":[{"x":[1,0,0,0],"u":[0.5],"x_next":[1,0,0]}]})"),
           std::string(R"({"transitions":[{"x":[1,0,0],"u":[0.5]}]})"),
           std::string(R"({"transitions":[{"x":[1,0,"0"],"u":[0.5],"x_next":[1,0,0]}]})"),
           std::string(R"({"transitions":[{"x":[1,0,0],"u":[0.5],"x_next":[1,0,0],"t":null}]})"),
           std::string(R"({"transitions":[{"x":[1,0,1e400],"u":[0.5],"x_next":[1,0,0]}]})"),
           std::string(R"({"transitions":[{"x":[1,0,NaN],"u":[0.5],"x_next":[1,0,0]}]})"),
           std::string(R"({"transitions":[{"x":[1,0,-0.0],"u":[0.5],"x_next":[1,0,0]}]})"),
           std::string(R"({"transitions":[{"x":[1,0,0],"u":[0.5],"x_next":[1,0,0],"w":1}]})"),
           std::string(R"({"transitions":{"x":[1,0,0]}})"),
           std::string(R"([{"x":[1,0,0],"u":[0.5],"x_next":[1,0,0]}])"),
           std::string("{\"transitions\":[{\"x\":[1,0,0],\"u\":[0.5],\"x_next\":[1,0,0],"
                       "\"t\":\"\xff\"}]}"),
       }) {
    INFO(body);
    CHECK_FALSE(FastParseTransitions(body, c));
  }
}

}  // namespace
}  // namespace sindyrl
