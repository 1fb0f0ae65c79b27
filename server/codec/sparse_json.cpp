// model.kind sindy and ls: the feature library, the optimizer, and the report of Ξ.

#include "codec/kind_codecs.hpp"
#include "limits/budget.hpp"

namespace sindyrl::codec {

void ReadSparseModel(const json& model, bool request, ModelOptions* m) {
  Fields f(model, "model", {"kind", "library", "optimizer", "nn"});
  if (f.Has("nn")) {
    ThrowInvalid(std::string("model.nn applies to model.kind nn only, not ") +
                 ModelKindName(m->kind));
  }
  if (const json* lib = f.Find("library")) {
    Fields l(*lib, "model.library", {"polynomial_degree", "include_bias", "terms"});
    if (const json* d = l.Find("polynomial_degree")) {
      m->library.polynomial_degree = IntegerInt(*d, l.Path("polynomial_degree"));
    }
    if (const json* b = l.Find("include_bias")) {
      m->library.include_bias = Bool(*b, l.Path("include_bias"));
    }
    if (const json* t = l.Find("terms")) {
      Array(*t, l.Path("terms"));
      if (request && t->size() > static_cast<size_t>(kMaxFeatures)) {
        ThrowInvalid("model.library.terms has " + std::to_string(t->size()) + " terms; at most " +
                     std::to_string(kMaxFeatures) + " are supported");
      }
      for (size_t i = 0; i < t->size(); ++i) {
        m->library.terms.push_back(String((*t)[i], At(l.Path("terms"), i)));
      }
    }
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
}

json SparseModelOptionsToJson(const ModelOptions& m) {
  const LibraryOptions& lib = m.library;
  const std::optional<int> degree = lib.degree();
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
  return {{"kind", ModelKindName(m.kind)},
          {"library",
           {{"polynomial_degree", degree ? json(*degree) : json(nullptr)},
            {"include_bias", lib.include_bias},
            {"terms", lib.terms}}},
          {"optimizer", optimizer}};
}

void AddSparseReport(const SparseModel& model, json* out) {
  const FitResult& r = model.fit();
  (*out)["features"] = model.features();
  (*out)["coefficients"] = MatrixToJson(r.coefficients);
  (*out)["equations"] = model.equations();
  json& fit = (*out)["fit"];
  fit["samples"] = r.samples;
  fit["rmse"] = VectorToJson(r.rmse);
  fit["nonzero"] = r.nonzero;
  fit["seconds"] = FiniteOrNull(r.seconds);
  fit["iterations"] = r.iterations;
}

}  // namespace sindyrl::codec
