#pragma once
// The files of a --data-dir (docs/operations.md, "Data directory"):
//
//   DIR/FORMAT                     "sindyrl-data 1"
//   DIR/sessions/ID/config.json    {"format", "id", "tenant", "created_at", "config"}, written
//                                  once, before the session is visible
//   DIR/sessions/ID/snapshot-G.bin the whole state up to generation G (absent for G = 0)
//   DIR/sessions/ID/log-G.bin      what happened after that snapshot: transition batches and
//                                  fitted models, appended per request (common/store/record_log)
//
// Records of both kinds of file, and the transitions payload they share.

#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "replay/replay_buffer.hpp"
#include "store/record_log.hpp"

namespace sindyrl::store {

inline constexpr const char* kFormatLine = "sindyrl-data 1";
inline constexpr int kConfigFormat = 1;
inline constexpr std::string_view kLogMagic = "SRLLOG01";
inline constexpr std::string_view kSnapshotMagic = "SRLSNAP1";

// Record types.
inline constexpr uint8_t kTransitions = 1;
inline constexpr uint8_t kModel = 2;
inline constexpr uint8_t kPolicy = 3;  // dyna: a trained policy (policy_codec.hpp)
inline constexpr uint8_t kSnapshotHeader = 10;
inline constexpr uint8_t kSnapshotEnd = 11;

// Transitions per record of a snapshot.
inline constexpr int64_t kSnapshotChunkRows = 8192;

std::string LogName(uint64_t generation);       // "log-G.bin"
std::string SnapshotName(uint64_t generation);  // "snapshot-G.bin"
// "log-12.bin" → 12 for prefix "log-"; nothing for any other name.
std::optional<uint64_t> Generation(const std::string& name, const std::string& prefix);

// Error(kInternal) with `message`: what a damaged or unreadable directory raises.
[[noreturn]] void Fail(const std::string& message);

// The codecs' parts: a matrix [u32 rows][u32 cols][doubles, column-major], a vector [u32 n]
// [doubles], strings [u32 n][n × (u32 length, bytes)]. The readers check the sizes against
// what is left before allocating.
void PutMatrix(ByteWriter* w, const Eigen::MatrixXd& m);
Eigen::MatrixXd GetMatrix(ByteReader* r);
void PutVector(ByteWriter* w, const Eigen::VectorXd& v);
Eigen::VectorXd GetVector(ByteReader* r);
void PutStrings(ByteWriter* w, const std::vector<std::string>& s);
std::vector<std::string> GetStrings(ByteReader* r);

// A transitions payload: [u32 count][u32 stride][count × stride doubles], rows as
// ReplayBuffer stores them (x, u, x_next, t).
void PutRows(ByteWriter* w, const double* rows, int64_t count, int stride);
std::string EncodeTransitions(std::span<const Transition> batch, int nx, int nu);
// Appends the rows of a transitions payload; returns how many.
int64_t DecodeRows(std::string_view payload, int stride, const std::string& where,
                   std::vector<double>* rows);

}  // namespace sindyrl::store
