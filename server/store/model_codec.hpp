#pragma once
// The binary form of a published model in the journal and snapshots: everything a model
// report and a prediction need, doubles bit for bit, so a restarted daemon answers exactly
// as before. One encoder/decoder pair per family of model kinds (the alternatives of
// ModelSnapshot::Fitted); the layout of each is what docs/operations.md calls format 1.
//
//   [i64 version][i64 at_transition][string kind] then, by kind:
//   sindy, ls: coefficients (u32 rows, u32 cols, doubles), i32 iterations, rmse (u32 n,
//              doubles), i32 nonzero, i32 samples, f64 seconds, features, equations (u32 n,
//              strings); then, for an ensemble only, u8 1, u32 members, each one's
//              coefficients (a daemon from before ensembles cannot read those records back)
//   nn:        u32 layers, per layer w and b (matrices), the fit report's fields

#include <string>
#include <string_view>

#include "session/session.hpp"

namespace sindyrl::store {

std::string EncodeModel(const ModelSnapshot& snapshot);
// A model of `session`'s kind, checked against its configuration (shapes, layer sizes).
// Error(kInternal) naming `where` when the record does not fit the session.
SnapshotPtr DecodeModel(std::string_view payload, const Session& session, const std::string& where);

}  // namespace sindyrl::store
