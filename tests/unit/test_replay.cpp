// ReplayBuffer: a ring of the most recent transitions, read oldest first.

#include <catch2/catch.hpp>

#include "replay/replay_buffer.hpp"

namespace sindyrl {
namespace {

// Transition i: x = (i, 10i), u = (−i), x_next = (i + 1, 10i + 10), t = 0.5i.
Transition Numbered(int i) {
  Transition t;
  t.x = Eigen::Vector2d(i, 10.0 * i);
  t.u = Eigen::VectorXd::Constant(1, -i);
  t.x_next = Eigen::Vector2d(i + 1, 10.0 * i + 10.0);
  t.t = 0.5 * i;
  return t;
}

// Rows of the batch are transitions first, first + 1, ...
void CheckBatch(const TransitionBatch& b, int first, int count) {
  REQUIRE(b.rows() == count);
  REQUIRE(b.x.cols() == 2);
  REQUIRE(b.u.cols() == 1);
  REQUIRE(b.x_next.cols() == 2);
  REQUIRE(b.t.size() == count);
  for (int r = 0; r < count; ++r) {
    const Transition want = Numbered(first + r);
    CAPTURE(first, r);
    CHECK(b.x.row(r) == want.x.transpose());
    CHECK(b.u.row(r) == want.u.transpose());
    CHECK(b.x_next.row(r) == want.x_next.transpose());
    CHECK(b.t(r) == want.t);
  }
}

TEST_CASE("replay buffer: fills up to capacity, then keeps the newest", "[replay]") {
  ReplayBuffer buffer(2, 1, 3);
  CHECK(buffer.empty());
  CHECK(buffer.size() == 0);
  CHECK(buffer.capacity() == 3);
  CHECK(buffer.total_pushed() == 0);
  CHECK(buffer.Recent(0).rows() == 0);

  buffer.Push(Numbered(0));
  buffer.Push(Numbered(1));
  CHECK(buffer.size() == 2);
  CHECK(buffer.last_t() == 0.5);
  CheckBatch(buffer.Recent(0), 0, 2);
  CheckBatch(buffer.Recent(5), 0, 2);

  for (int i = 2; i < 8; ++i) buffer.Push(Numbered(i));  // wraps around twice
  CHECK_FALSE(buffer.empty());
  CHECK(buffer.size() == 3);
  CHECK(buffer.total_pushed() == 8);
  CHECK(buffer.last_t() == 3.5);
  CheckBatch(buffer.Recent(0), 5, 3);
  CheckBatch(buffer.Recent(-1), 5, 3);
  CheckBatch(buffer.Recent(3), 5, 3);
  CheckBatch(buffer.Recent(2), 6, 2);
  CheckBatch(buffer.Recent(1), 7, 1);
  CheckBatch(buffer.Recent(100), 5, 3);
}

TEST_CASE("replay buffer: At(i) counts from the oldest stored", "[replay]") {
  ReplayBuffer buffer(2, 1, 4);
  for (int i = 0; i < 6; ++i) buffer.Push(Numbered(i));
  for (int i = 0; i < 4; ++i) {
    const Transition got = buffer.At(i), want = Numbered(i + 2);
    CAPTURE(i);
    CHECK(got.x == want.x);
    CHECK(got.u == want.u);
    CHECK(got.x_next == want.x_next);
    CHECK(got.t == want.t);
  }
}

TEST_CASE("replay buffer: every wrap position reads back in order", "[replay]") {
  for (int pushed = 1; pushed <= 12; ++pushed) {
    ReplayBuffer buffer(2, 1, 5);
    for (int i = 0; i < pushed; ++i) buffer.Push(Numbered(i));
    const int stored = std::min(pushed, 5);
    CAPTURE(pushed);
    CHECK(buffer.size() == stored);
    CheckBatch(buffer.Recent(0), pushed - stored, stored);
  }
}

TEST_CASE("replay buffer: no actions", "[replay]") {
  ReplayBuffer buffer(1, 0, 2);
  Transition t;
  t.x = Eigen::VectorXd::Constant(1, 1.0);
  t.u = Eigen::VectorXd(0);
  t.x_next = Eigen::VectorXd::Constant(1, 2.0);
  buffer.Push(t);
  const TransitionBatch b = buffer.Recent(0);
  REQUIRE(b.rows() == 1);
  CHECK(b.u.cols() == 0);
  CHECK(b.x_next(0, 0) == 2.0);
}

}  // namespace
}  // namespace sindyrl
