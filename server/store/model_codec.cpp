#include "store/model_codec.hpp"

#include "library/feature_library.hpp"
#include "mechanics/mass_matrix_basis.hpp"
#include "store/store_format.hpp"

namespace sindyrl::store {
namespace {

// ---- sindy, ls ----

constexpr uint8_t kMembersTag = 1;

// A fit's report after its coefficients, in both forms' records: iterations, rmse, nonzero,
// samples, seconds (the support follows from the coefficients).
void PutFitReport(const FitResult& f, ByteWriter* w) {
  w->Put<int32_t>(f.iterations);
  PutVector(w, f.rmse);
  w->Put<int32_t>(f.nonzero);
  w->Put<int32_t>(f.samples);
  w->Put<double>(f.seconds);
}

void GetFitReport(ByteReader* r, FitResult* f) {
  f->support = f->coefficients.array() != 0.0;
  f->iterations = r->Get<int32_t>();
  f->rmse = GetVector(r);
  f->nonzero = r->Get<int32_t>();
  f->samples = r->Get<int32_t>();
  f->seconds = r->Get<double>();
}

void EncodeSparse(const SparseModel& m, ByteWriter* w) {
  const FitResult& f = m.fit();
  PutMatrix(w, f.coefficients);
  PutFitReport(f, w);
  PutStrings(w, m.features());
  PutStrings(w, m.equations());
  // An ensemble's members follow (a record of a single model ends here, as format 1 began).
  if (m.ensemble_size() > 0) {
    w->Put<uint8_t>(kMembersTag);
    w->Put<uint32_t>(static_cast<uint32_t>(m.ensemble_size()));
    for (int k = 0; k < m.ensemble_size(); ++k) PutMatrix(w, m.sparse_member(k).coefficients());
  }
}

std::shared_ptr<const SparseModel> DecodeSparse(ByteReader* r, const Session& session,
                                                const std::string& where) {
  const SessionConfig& c = session.config();
  const FeatureLibrary* library = session.learner().library();
  if (!library) Fail(where + ": a sparse model in a session without a feature library");
  FitResult f;
  f.coefficients = GetMatrix(r);
  if (f.coefficients.rows() != c.state_dim() ||
      f.coefficients.cols() != static_cast<Eigen::Index>(library->size())) {
    Fail(where + ": coefficients of the wrong shape for this session's library");
  }
  GetFitReport(r, &f);
  GetStrings(r);  // the features: the library's names, which the model derives again
  std::vector<std::string> equations = GetStrings(r);
  std::vector<Eigen::MatrixXd> members;
  if (!r->done()) {
    if (r->Get<uint8_t>() != kMembersTag) Fail(where + ": a sparse model with an unknown trailer");
    const auto n = r->Get<uint32_t>();
    if (n < 1 || n > 1000) Fail(where + ": an ensemble of " + std::to_string(n) + " members");
    for (uint32_t k = 0; k < n; ++k) {
      members.push_back(GetMatrix(r));
      if (members.back().rows() != f.coefficients.rows() ||
          members.back().cols() != f.coefficients.cols()) {
        Fail(where + ": a member's coefficients of the wrong shape");
      }
    }
  }
  const ModelTime time = c.model.derivative == DerivativeTarget::kDiscrete ? ModelTime::kDiscrete
                                                                           : ModelTime::kContinuous;
  return std::make_shared<const SparseModel>(c.model.kind, *library, c.state_dim(), c.action_dim(),
                                             std::move(f), std::move(equations), time,
                                             std::move(members));
}

// ---- model.form mass_matrix (sindy, ls) ----

void EncodeMassMatrix(const MassMatrixModel& m, ByteWriter* w) {
  const FitResult& f = m.fit();
  PutMatrix(w, m.mass_coefficients());
  PutMatrix(w, f.coefficients);
  PutFitReport(f, w);
  // An ensemble's members follow, as for the explicit form.
  if (m.ensemble_size() > 0) {
    w->Put<uint8_t>(kMembersTag);
    w->Put<uint32_t>(static_cast<uint32_t>(m.ensemble_size()));
    for (int k = 0; k < m.ensemble_size(); ++k) {
      PutMatrix(w, m.mass_member(k).mass_coefficients());
      PutMatrix(w, m.mass_member(k).coefficients());
    }
  }
}

std::shared_ptr<const MassMatrixModel> DecodeMassMatrix(ByteReader* r, const Session& session,
                                                        const std::string& where) {
  const SessionConfig& c = session.config();
  const std::shared_ptr<const MassMatrixBasis> basis = session.learner().mass_matrix_basis();
  if (!basis) Fail(where + ": a mass-matrix model in a session of another form");
  const MassMatrixBasis& b = *basis;
  Eigen::MatrixXd mass = GetMatrix(r);
  FitResult f;
  f.coefficients = GetMatrix(r);
  if (mass.rows() != b.nv() || mass.cols() != b.nv() * b.trig_size() ||
      f.coefficients.rows() != c.state_dim() || f.coefficients.cols() != b.force_size()) {
    Fail(where + ": mass-matrix coefficients of the wrong shape for this session's mechanics");
  }
  GetFitReport(r, &f);
  std::vector<std::shared_ptr<const MassMatrixModel>> members;
  if (!r->done()) {
    if (r->Get<uint8_t>() != kMembersTag)
      Fail(where + ": a mass-matrix model with an unknown trailer");
    const auto n = r->Get<uint32_t>();
    if (n < 1 || n > 1000) Fail(where + ": an ensemble of " + std::to_string(n) + " members");
    for (uint32_t k = 0; k < n; ++k) {
      Eigen::MatrixXd a = GetMatrix(r);
      FitResult g;
      g.coefficients = GetMatrix(r);
      if (a.rows() != mass.rows() || a.cols() != mass.cols() ||
          g.coefficients.rows() != f.coefficients.rows() ||
          g.coefficients.cols() != f.coefficients.cols()) {
        Fail(where + ": a member's mass-matrix coefficients of the wrong shape");
      }
      g.support = g.coefficients.array() != 0.0;
      members.push_back(
          std::make_shared<const MassMatrixModel>(c.model.kind, basis, std::move(a), std::move(g)));
    }
  }
  return std::make_shared<const MassMatrixModel>(c.model.kind, basis, std::move(mass), std::move(f),
                                                 std::move(members));
}

// ---- nn ----

void EncodeNn(const NnModel& m, ByteWriter* w) {
  const Mlp& net = m.network();
  w->Put<uint32_t>(static_cast<uint32_t>(net.num_layers()));
  for (const DenseLayer& l : net.layers()) {
    PutMatrix(w, l.w);
    PutMatrix(w, l.b);
  }
  const NnFitReport& r = m.report();
  w->Put<uint32_t>(static_cast<uint32_t>(r.layers.size()));
  for (int s : r.layers) w->Put<int32_t>(s);
  w->PutString(r.architecture);
  w->Put<int64_t>(r.parameters);
  w->Put<int64_t>(r.samples);
  w->Put<int32_t>(r.steps);
  w->Put<int64_t>(r.total_steps);
  w->Put<int64_t>(r.fit_index);
  w->Put<double>(r.initial_loss);
  w->Put<double>(r.loss);
  PutVector(w, r.rmse);
  w->Put<double>(r.seconds);
}

std::shared_ptr<const NnModel> DecodeNn(ByteReader* r, const Session& session,
                                        const std::string& where) {
  const SessionConfig& c = session.config();
  const auto layers = r->Get<uint32_t>();
  if (layers < 1 || layers > 64) {
    Fail(where + ": a network with " + std::to_string(layers) + " layers");
  }
  Mlp net;
  MlpParameters& p = *net.mutable_layers();
  for (uint32_t l = 0; l < layers; ++l) {
    DenseLayer d;
    d.w = GetMatrix(r);
    const Eigen::MatrixXd b = GetMatrix(r);
    if (b.rows() != 1 || b.cols() != d.w.cols() || (l > 0 && d.w.rows() != p.back().w.cols())) {
      Fail(where + ": a network whose layers do not fit together");
    }
    d.b = b;
    p.push_back(std::move(d));
  }
  NnFitReport rep;
  const auto n = r->Get<uint32_t>();
  if (n > 64) Fail(where + ": a network report with " + std::to_string(n) + " layers");
  for (uint32_t i = 0; i < n; ++i) rep.layers.push_back(r->Get<int32_t>());
  rep.architecture = r->GetString();
  rep.parameters = r->Get<int64_t>();
  rep.samples = r->Get<int64_t>();
  rep.steps = r->Get<int32_t>();
  rep.total_steps = r->Get<int64_t>();
  rep.fit_index = r->Get<int64_t>();
  rep.initial_loss = r->Get<double>();
  rep.loss = r->Get<double>();
  rep.rmse = GetVector(r);
  rep.seconds = r->Get<double>();
  try {
    return std::make_shared<const NnModel>(std::move(net), c.state_dim(), c.action_dim(),
                                           std::move(rep));
  } catch (const Error& e) {
    Fail(where + ": " + e.what());
  }
}

}  // namespace

std::string EncodeModel(const ModelSnapshot& m) {
  ByteWriter w;
  w.Put<int64_t>(m.version);
  w.Put<int64_t>(m.at_transition);
  w.PutString(ModelKindName(m.kind()));
  if (const SparseModel* s = m.sparse()) EncodeSparse(*s, &w);
  if (const MassMatrixModel* mm = m.mass_matrix()) EncodeMassMatrix(*mm, &w);
  if (const NnModel* n = m.nn()) EncodeNn(*n, &w);
  return std::move(w.str());
}

SnapshotPtr DecodeModel(std::string_view payload, const Session& session,
                        const std::string& where) {
  const SessionConfig& c = session.config();
  ByteReader r(payload, where);
  auto m = std::make_shared<ModelSnapshot>();
  m->version = r.Get<int64_t>();
  m->at_transition = r.Get<int64_t>();
  const std::string kind = r.GetString();
  if (!session.learner().has_model() || kind != ModelKindName(c.model.kind)) {
    Fail(where + ": a " + kind + " model in a session whose model.kind is " +
         ModelKindName(c.model.kind) +
         (session.learner().has_model() ? "" : " and whose learner has no model"));
  }
  switch (c.model.kind) {
    case ModelKind::kSindy:
    case ModelKind::kLs:
      if (c.model.form == ModelForm::kMassMatrix) {
        m->model = DecodeMassMatrix(&r, session, where);
      } else {
        m->model = DecodeSparse(&r, session, where);
      }
      break;
    case ModelKind::kNn:
      m->model = DecodeNn(&r, session, where);
      break;
  }
  if (!r.done()) Fail(where + ": a model record is longer than its contents");
  return m;
}

}  // namespace sindyrl::store
