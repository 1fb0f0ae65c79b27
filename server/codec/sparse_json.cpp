// model.kind sindy and ls: the derivative target, the feature library, the optimizer, the
// ensemble, and the report of Ξ.

#include "codec/kind_codecs.hpp"
#include "limits/budget.hpp"

namespace sindyrl::codec {

void ReadLibrary(const json& lib, const std::string& path, bool request, LibraryOptions* out,
                 bool reports_dropped) {
  const Fields l =
      reports_dropped
          ? Fields(lib, path,
                   {"polynomial_degree", "include_bias", "terms", "angle_identities", "dropped"})
          : Fields(lib, path, {"polynomial_degree", "include_bias", "terms", "angle_identities"});
  if (const json* d = l.Find("polynomial_degree")) {
    out->polynomial_degree = IntegerInt(*d, l.Path("polynomial_degree"));
  }
  if (const json* b = l.Find("include_bias")) out->include_bias = Bool(*b, l.Path("include_bias"));
  if (const json* t = l.Find("terms")) {
    Array(*t, l.Path("terms"));
    if (request && t->size() > static_cast<size_t>(kMaxFeatures)) {
      ThrowInvalid(l.Path("terms") + " has " + std::to_string(t->size()) + " terms; at most " +
                   std::to_string(kMaxFeatures) + " are supported");
    }
    for (size_t i = 0; i < t->size(); ++i) {
      out->terms.push_back(String((*t)[i], At(l.Path("terms"), i)));
    }
  }
  if (const json* a = l.Find("angle_identities")) {
    const std::optional<AngleIdentities> mode =
        ParseAngleIdentities(String(*a, l.Path("angle_identities")));
    if (!mode) {
      ThrowInvalid(l.Path("angle_identities") + " must be reduce or keep, got " + Shown(*a));
    }
    out->angle_identities = *mode;
  }
  // What the session object reports the identities left out: derived, so a body that posts a
  // session object back may carry it; it is checked for shape and otherwise ignored.
  if (const json* d = l.Find("dropped")) {
    Array(*d, l.Path("dropped"));
    for (size_t i = 0; i < d->size(); ++i) String((*d)[i], At(l.Path("dropped"), i));
  }
}

json LibraryOptionsToJson(const LibraryOptions& lib, AngleIdentities identities) {
  const std::optional<int> degree = lib.degree();
  return {{"polynomial_degree", degree ? json(*degree) : json(nullptr)},
          {"include_bias", lib.include_bias},
          {"terms", lib.terms},
          {"angle_identities", AngleIdentitiesName(identities)}};
}

namespace {

void ReadEnsemble(const json& v, EnsembleOptions* e) {
  Fields f(v, "model.ensemble",
           {"n_models", "bagging", "replace", "n_subset", "library_ensemble",
            "n_candidates_to_drop", "aggregate", "seed"});
  if (const json* x = f.Find("n_models")) e->n_models = IntegerInt(*x, f.Path("n_models"));
  if (const json* x = f.Find("bagging")) e->bagging = Bool(*x, f.Path("bagging"));
  if (const json* x = f.Find("replace")) e->replace = Bool(*x, f.Path("replace"));
  if (const json* x = f.Find("n_subset")) e->n_subset = Integer(*x, f.Path("n_subset"));
  if (const json* x = f.Find("library_ensemble")) {
    e->library_ensemble = Bool(*x, f.Path("library_ensemble"));
  }
  if (const json* x = f.Find("n_candidates_to_drop")) {
    e->n_candidates_to_drop = IntegerInt(*x, f.Path("n_candidates_to_drop"));
  }
  if (const json* x = f.Find("aggregate")) {
    const std::optional<EnsembleAggregate> a =
        ParseEnsembleAggregate(String(*x, f.Path("aggregate")));
    if (!a) ThrowInvalid("model.ensemble.aggregate must be median or mean, got " + Shown(*x));
    e->aggregate = *a;
  }
  if (const json* x = f.Find("seed")) e->seed = Unsigned(*x, f.Path("seed"));
}

}  // namespace

void ReadSparseModel(const json& model, bool request, ModelOptions* m) {
  Fields f(model, "model", ModelFields());
  if (f.Has("nn")) {
    ThrowInvalid(std::string("model.nn applies to model.kind nn only, not ") +
                 ModelKindName(m->kind));
  }
  if (const json* d = f.Find("derivative")) {
    const std::optional<DerivativeTarget> t = ParseDerivativeTarget(String(*d, "model.derivative"));
    if (!t)
      ThrowInvalid("model.derivative must be forward, midpoint or discrete, got " + Shown(*d));
    m->derivative = *t;
  }
  if (const json* lib = f.Find("library")) {
    if (m->form == ModelForm::kMassMatrix) {
      ThrowInvalid(
          "model.library does not apply to model.form mass_matrix (its libraries follow from "
          "model.mechanics); remove it");
    }
    ReadLibrary(*lib, "model.library", request, &m->library, true);
  }
  if (const json* o = f.Find("optimizer")) {
    if (m->kind == ModelKind::kLs) {
      Fields opt(*o, "model.optimizer", {"alpha"}, " for model.kind ls (it takes only alpha)");
      if (const json* a = opt.Find("alpha")) m->ridge.alpha = Number(*a, opt.Path("alpha"));
    } else {
      Fields opt(*o, "model.optimizer",
                 {"threshold", "alpha", "max_iter", "normalize_columns", "unbias"});
      StlsqOptions& s = m->stlsq;
      if (const json* x = opt.Find("threshold")) s.threshold = Number(*x, opt.Path("threshold"));
      if (const json* x = opt.Find("alpha")) s.alpha = Number(*x, opt.Path("alpha"));
      if (const json* x = opt.Find("max_iter")) s.max_iter = IntegerInt(*x, opt.Path("max_iter"));
      if (const json* x = opt.Find("normalize_columns")) {
        s.normalize_columns = Bool(*x, opt.Path("normalize_columns"));
      }
      if (const json* x = opt.Find("unbias")) s.unbias = Bool(*x, opt.Path("unbias"));
    }
  }
  if (const json* e = f.Find("ensemble")) {
    m->ensemble.emplace();
    ReadEnsemble(*e, &*m->ensemble);
  }
}

json SparseModelOptionsToJson(const SessionConfig& c) {
  const ModelOptions& m = c.model;
  const LibraryOptions& lib = m.library;
  json optimizer;
  if (m.kind == ModelKind::kLs) {
    optimizer = {{"alpha", m.ridge.alpha}};
  } else {
    const StlsqOptions& s = m.stlsq;
    optimizer = {{"threshold", s.threshold},
                 {"alpha", s.alpha},
                 {"max_iter", s.max_iter},
                 {"normalize_columns", s.normalize_columns},
                 {"unbias", s.unbias}};
  }
  json out = {{"kind", ModelKindName(m.kind)},
              {"form", ModelFormName(m.form)},
              {"derivative", DerivativeTargetName(m.derivative)},
              {"optimizer", optimizer}};
  // The mass-matrix form's libraries follow from its mechanics (the caller adds them).
  if (m.form == ModelForm::kExplicit) {
    out["library"] = LibraryOptionsToJson(lib, c.angle_identities());
  }
  if (const std::optional<EnsembleOptions>& e = m.ensemble) {
    out["ensemble"] = {{"n_models", e->n_models},
                       {"bagging", e->bagging},
                       {"replace", e->replace},
                       {"n_subset", e->n_subset ? json(*e->n_subset) : json(nullptr)},
                       {"library_ensemble", e->library_ensemble},
                       {"n_candidates_to_drop", e->n_candidates_to_drop},
                       {"aggregate", EnsembleAggregateName(e->aggregate)},
                       {"seed", e->seed}};
  }
  return out;
}

namespace {

// The fit's report under "fit", as both forms give it.
void AddFitReport(const FitResult& r, json* out) {
  json& fit = (*out)["fit"];
  fit["samples"] = r.samples;
  fit["rmse"] = VectorToJson(r.rmse);
  fit["nonzero"] = r.nonzero;
  fit["seconds"] = FiniteOrNull(r.seconds);
  fit["iterations"] = r.iterations;
}

}  // namespace

void AddSparseReport(const SparseModel& model, const SessionConfig& config, bool members,
                     json* out) {
  const FitResult& r = model.fit();
  (*out)["features"] = model.features();
  (*out)["coefficients"] = MatrixToJson(r.coefficients);
  (*out)["equations"] = model.equations();
  AddFitReport(r, out);
  if (model.ensemble_size() == 0 || !config.model.ensemble) return;
  std::vector<Eigen::MatrixXd> coefficients;
  for (int m = 0; m < model.ensemble_size(); ++m) {
    coefficients.push_back(model.sparse_member(m).coefficients());
  }
  Eigen::MatrixXd center, stddev, inclusion;
  SummarizeMembers(coefficients, config.model.ensemble->aggregate, &center, &stddev, &inclusion);
  (*out)["ensemble"] = {{"n_models", model.ensemble_size()},
                        {"aggregate", EnsembleAggregateName(config.model.ensemble->aggregate)},
                        {"coefficients_std", MatrixToJson(stddev)},
                        {"inclusion_probability", MatrixToJson(inclusion)}};
  if (members) {
    json list = json::array();
    for (const Eigen::MatrixXd& c : coefficients) list.push_back(MatrixToJson(c));
    (*out)["members"] = std::move(list);
  }
}

namespace {

// An ensemble's statistics of the form: Ξ's as the explicit form reports them, A's per velocity
// row in the layout of mass_matrix[i].coefficients.
void AddMassMatrixEnsemble(const MassMatrixModel& model, const SessionConfig& config, bool members,
                           json* out) {
  const int n = model.ensemble_size(), nv = model.basis().nv();
  const EnsembleAggregate aggregate = config.model.ensemble->aggregate;
  std::vector<Eigen::MatrixXd> xis, lhs;
  for (int m = 0; m < n; ++m) {
    const MassMatrixModel& member = model.mass_member(m);
    xis.push_back(member.coefficients());
    Eigen::MatrixXd rows(nv, member.lhs_coefficients(0).size());
    for (int i = 0; i < nv; ++i) rows.row(i) = member.lhs_coefficients(i);
    lhs.push_back(std::move(rows));
  }
  Eigen::MatrixXd center, stddev, inclusion, lhs_center, lhs_std, lhs_inclusion;
  SummarizeMembers(xis, aggregate, &center, &stddev, &inclusion);
  SummarizeMembers(lhs, aggregate, &lhs_center, &lhs_std, &lhs_inclusion);
  (*out)["ensemble"] = {{"n_models", n},
                        {"aggregate", EnsembleAggregateName(aggregate)},
                        {"coefficients_std", MatrixToJson(stddev)},
                        {"inclusion_probability", MatrixToJson(inclusion)},
                        {"mass_matrix_std", MatrixToJson(lhs_std)},
                        {"mass_matrix_inclusion_probability", MatrixToJson(lhs_inclusion)}};
  if (!members) return;
  json list = json::array(), mass = json::array();
  for (int m = 0; m < n; ++m) {
    list.push_back(MatrixToJson(xis[static_cast<size_t>(m)]));
    mass.push_back(MatrixToJson(lhs[static_cast<size_t>(m)]));
  }
  (*out)["members"] = std::move(list);
  (*out)["mass_matrix_members"] = std::move(mass);
}

}  // namespace

void AddMassMatrixReport(const MassMatrixModel& model, const SessionConfig& config, bool members,
                         json* out) {
  const FitResult& r = model.fit();
  const MassMatrixBasis& b = model.basis();
  (*out)["form"] = ModelFormName(ModelForm::kMassMatrix);
  (*out)["features"] = model.features();
  (*out)["coefficients"] = MatrixToJson(r.coefficients);
  json rows = json::array();
  for (int i = 0; i < b.nv(); ++i) {
    rows.push_back({{"state", b.state_names()[static_cast<size_t>(b.velocity(i))]},
                    {"terms", model.lhs_names(i)},
                    {"coefficients", VectorToJson(model.lhs_coefficients(i).transpose())}});
  }
  (*out)["mass_matrix"] = std::move(rows);
  (*out)["equations"] = model.equations();
  AddFitReport(r, out);
  if (model.ensemble_size() > 0 && config.model.ensemble) {
    AddMassMatrixEnsemble(model, config, members, out);
  }
}

}  // namespace sindyrl::codec
