// `sindyrl simulate`: the CSV format, the recorded (clipped) action, seeding, and clear errors.

#include <catch2/catch.hpp>
#include <sstream>

#include "envs.hpp"
#include "process.hpp"
#include "simulate.hpp"

using namespace sindyrl;
using sindyrl::test::RunClient;
using sindyrl::test::TempDir;
using sindyrl::test::WriteText;

namespace {

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream s(text);
  for (std::string line; std::getline(s, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> Fields(const std::string& line) {
  std::vector<std::string> f;
  size_t start = 0;
  for (;;) {
    const size_t comma = line.find(',', start);
    f.push_back(line.substr(start, comma - start));
    if (comma == std::string::npos) return f;
    start = comma + 1;
  }
}

std::string SimulateText(const std::string& env, const std::string& actions,
                         std::optional<std::vector<double>> init, uint64_t seed = 0) {
  TempDir dir;
  WriteText(dir.path() / "a.txt", actions);
  SimulateOptions o;
  o.env = env;
  o.actions_path = (dir.path() / "a.txt").string();
  o.init = init;
  o.seed = seed;
  std::ostringstream out;
  Simulate(o, out);
  return out.str();
}

}  // namespace

TEST_CASE("simulate writes a header, one row per action and the final state", "[simulate]") {
  const auto lines =
      Lines(SimulateText("pendulum", "0.5\n9\n-1e1\n", std::vector<double>{0.1, -0.2}));
  REQUIRE(lines.size() == 5);
  CHECK(lines[0] == "t,theta,theta_dot,u");
  CHECK(lines[1] == "0,0.10000000000000001,-0.20000000000000001,0.5");
  // The recorded action is the clipped one.
  CHECK(Fields(lines[2])[3] == "4");
  CHECK(Fields(lines[3])[3] == "-4");
  CHECK(Fields(lines[2])[0] == "0.050000000000000003");  // %.17g
  const auto last = Fields(lines[4]);
  REQUIRE(last.size() == 4);
  CHECK(last[3].empty());
  CHECK(last[0] == "0.15000000000000002");

  // Each row's state is the true simulator's step from the previous row.
  const auto env = MakeEnvironment("pendulum");
  Eigen::VectorXd x(2);
  x << 0.1, -0.2;
  x = env->Step(x, 0.5, 0.0);
  x = env->Step(x, 4.0, 0.05);
  CHECK(std::stod(Fields(lines[3])[1]) == x(0));
  CHECK(std::stod(Fields(lines[3])[2]) == x(1));
}

TEST_CASE("simulate's oscillator and gym-pendulum columns", "[simulate]") {
  const auto osc = Lines(SimulateText("oscillator", "1\n2\n", std::vector<double>{0.0, 0.0}));
  REQUIRE(osc.size() == 4);
  CHECK(osc[0] == "t,p,v,u,p_ref,omega2,gamma");
  CHECK(osc[1] == "0,0,0,1,0,1,0.5");
  const auto final_row = Fields(osc[3]);
  REQUIRE(final_row.size() == 7);
  CHECK(final_row[3].empty());
  CHECK(std::stod(final_row[4]) == Approx(OscillatorReference(0.1)));
  CHECK(std::stod(final_row[5]) == OscillatorOmega2(0.1));
  CHECK(std::stod(final_row[6]) == OscillatorGamma(0.1));

  const auto gym = Lines(SimulateText("gym-pendulum", "3\n", std::vector<double>{3.0, 7.9}));
  REQUIRE(gym.size() == 3);
  CHECK(gym[0] == "t,theta,theta_dot,u,reward");
  const auto first = Fields(gym[1]);
  CHECK(first[3] == "2");
  CHECK(std::stod(first[4]) == Approx(-(9.0 + 6.241 + 0.004)));
  const auto end = Fields(gym[2]);
  REQUIRE(end.size() == 5);
  CHECK(end[3].empty());
  CHECK(end[4].empty());
  CHECK(std::stod(end[2]) == 8.0);  // the speed clip
}

TEST_CASE("simulate draws the initial state from the seed", "[simulate]") {
  const auto a = SimulateText("oscillator", "0\n", std::nullopt, 9);
  const auto b = SimulateText("oscillator", "0\n", std::nullopt, 9);
  const auto c = SimulateText("oscillator", "0\n", std::nullopt, 10);
  CHECK(a == b);
  CHECK(a != c);
  Rng rng(9);
  const double p0 = rng.Uniform(-0.1, 0.1);
  CHECK(std::stod(Fields(Lines(a)[1])[1]) == p0);
}

TEST_CASE("simulate accepts an empty action file and a missing final newline", "[simulate]") {
  CHECK(Lines(SimulateText("pendulum", "", std::vector<double>{0.0, 0.0})).size() == 2);
  CHECK(Lines(SimulateText("pendulum", " 1.5 \r\n+2", std::vector<double>{0.0, 0.0})).size() == 4);
}

TEST_CASE("simulate names the line of a bad number", "[simulate]") {
  for (const auto& [text, reason] : std::vector<std::pair<std::string, std::string>>{
           {"0\n1\nabc\n", "line 3: 'abc' is not a number"},
           {"0\n\n1\n", "line 2: empty"},
           {"nan\n", "line 1: 'nan' is not finite"},
           {"1\ninf\n", "line 2: 'inf' is not finite"},
           {"1e999\n", "line 1: '1e999' is out of range"},
           {"1 2\n", "line 1: '1 2' is not a number"},
       }) {
    CAPTURE(text);
    CHECK_THROWS_WITH(SimulateText("pendulum", text, std::vector<double>{0.0, 0.0}),
                      Catch::Contains(reason));
  }
  SimulateOptions o;
  o.env = "pendulum";
  o.actions_path = "/nonexistent/actions.txt";
  std::ostringstream out;
  CHECK_THROWS_WITH(Simulate(o, out), Catch::Contains("cannot read actions file") &&
                                          Catch::Contains("/nonexistent/actions.txt"));
  CHECK(out.str().empty());
}

TEST_CASE("the simulate command: output and exit codes", "[simulate][cli]") {
  TempDir dir;
  const std::string actions = (dir.path() / "a.txt").string();
  WriteText(actions, "1\n-1\n");
  auto ok = RunClient("simulate pendulum --actions '" + actions + "' --init 0.1,0");
  CHECK(ok.code == 0);
  CHECK(Lines(ok.out).size() == 4);
  CHECK(ok.err.empty());

  auto bad_env = RunClient("simulate moon --actions '" + actions + "'");
  CHECK(bad_env.code == 2);
  CHECK_THAT(bad_env.err, Catch::Contains("unknown environment 'moon'"));
  CHECK(bad_env.out.empty());

  auto missing = RunClient("simulate pendulum --actions /nonexistent/file");
  CHECK(missing.code == 1);
  CHECK_THAT(missing.err, Catch::Contains("cannot read actions file '/nonexistent/file'"));
  CHECK(missing.out.empty());

  WriteText(actions, "1\n2\nx1\n");
  auto bad_number = RunClient("simulate oscillator --actions '" + actions + "'");
  CHECK(bad_number.code == 1);
  CHECK_THAT(bad_number.err, Catch::Contains("line 3: 'x1' is not a number"));
  CHECK(bad_number.out.empty());

  auto bad_init = RunClient("simulate pendulum --actions '" + actions + "' --init 1");
  CHECK(bad_init.code == 2);
  CHECK_THAT(bad_init.err, Catch::Contains("--init: expected two numbers THETA,THETADOT"));

  auto from_stdin = RunClient("simulate gym-pendulum --actions - --init 0,0");
  CHECK(from_stdin.code == 0);
  CHECK(Lines(from_stdin.out).size() == 2);  // no actions: header and the initial state
}

TEST_CASE("simulate's cartpole columns and its four-value --init", "[simulate][cartpole]") {
  const auto rows = Lines(SimulateText("cartpole", "12\n-3\n", std::vector<double>{0.1, 0, 3, 0}));
  REQUIRE(rows.size() == 4);
  CHECK(rows[0] == "t,x,x_dot,theta,theta_dot,u");
  CHECK(rows[1] == "0,0.10000000000000001,0,3,0,10");  // clipped to 10 N
  CHECK(Fields(rows[3]).size() == 6);
  CHECK(Fields(rows[3])[5].empty());
  // A state of the wrong size is refused with the environment's dimension.
  CHECK_THROWS_WITH(SimulateText("cartpole", "0\n", std::vector<double>{0.0, 0.0}),
                    Catch::Contains("cartpole's state has 4 values"));
  auto cli = RunClient("simulate cartpole --actions - --init 0,0,0.5,0");
  CHECK(cli.code == 0);
  CHECK(cli.out == "t,x,x_dot,theta,theta_dot,u\n0,0,0,0.5,0,\n");
}

TEST_CASE("simulate's cart-double-pendulum columns and its six-value --init",
          "[simulate][cart-double-pendulum]") {
  const auto rows = Lines(
      SimulateText("cart-double-pendulum", "25\n-3\n", std::vector<double>{0.1, 0, 3, 2, 0, 0}));
  REQUIRE(rows.size() == 4);
  CHECK(rows[0] == "t,x,x_dot,theta1,theta2,theta1_dot,theta2_dot,u");
  CHECK(rows[1] == "0,0.10000000000000001,0,3,2,0,0,20");  // clipped to 20 N
  CHECK(Fields(rows[3]).size() == 8);
  CHECK(Fields(rows[3])[7].empty());
  CHECK_THROWS_WITH(SimulateText("cart-double-pendulum", "0\n", std::vector<double>{0, 0, 0, 0}),
                    Catch::Contains("cart-double-pendulum's state has 6 values"));
  auto cli = RunClient("simulate cart-double-pendulum --actions - --init 0,0,0.5,-0.5,0,1");
  CHECK(cli.code == 0);
  CHECK(cli.out == "t,x,x_dot,theta1,theta2,theta1_dot,theta2_dot,u\n0,0,0,0.5,-0.5,0,1,\n");
  auto bad = RunClient("simulate cart-double-pendulum --actions - --init 0,0,0,0");
  CHECK(bad.code == 2);
  CHECK_THAT(bad.err, Catch::Contains("--init: expected six numbers "
                                      "X,XDOT,THETA1,THETA2,THETA1DOT,THETA2DOT, got '0,0,0,0'"));
  auto sixth = RunClient("simulate cart-double-pendulum --actions - --init 0,0,0,0,0,z");
  CHECK(sixth.code == 2);
  CHECK_THAT(sixth.err, Catch::Contains("--init: sixth value 'z' is not a number"));
}
