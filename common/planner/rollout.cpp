// Batched rollouts: the fused kernel for sparse models, the generic path (Derivative) for the
// rest, both cut into fixed work items (whole kernel blocks, or chunks of generic rows) that the
// worker threads share, so which thread runs an item never changes its bits.

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <thread>

#include "core/error.hpp"
#include "model/kernel_form.hpp"
#include "planner/parallel.hpp"
#include "planner/planner.hpp"
#include "planner/rollout_internal.hpp"

namespace sindyrl {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Rows per generic work item (fixed, so the model sees the same batches on any thread count).
constexpr Eigen::Index kGenericRows = 256;
// Row-steps from which an automatic evaluation hands work to the second core: ~20–50 µs of
// work, several times a helper's hand-over (µs when it is spinning, more from its futex).
constexpr double kKernelAutoMin = 16384;
constexpr double kGenericAutoMin = 2048;

std::atomic<int> g_rollout_threads{0};

// 64-byte aligned doubles, for the kernels' slot buffers.
class AlignedBuffer {
 public:
  double* Get(size_t n) {
    if (data_.size() < n + 8) data_.assign(n + 8, 0.0);
    auto p = reinterpret_cast<uintptr_t>(data_.data());
    return reinterpret_cast<double*>((p + 63) & ~uintptr_t{63});
  }

 private:
  std::vector<double> data_;
};

struct GenericScratch {
  Eigen::MatrixXd x, u, xdot, saved, k1, k2, k3, xs, us, ys;
  Eigen::VectorXd cost;
  std::vector<char> bad;
  std::vector<int> member;
  std::vector<Eigen::Index> rows;
  ModelScratch model;
};

}  // namespace

// Whether the helper pays on this workspace: on a machine whose other core is busy, handing it
// work makes an evaluation wait for its items, so an automatic evaluation that was not at least
// 20 % faster per row-step with it than without goes back to one thread for the next 32.
class ThreadChoice {
 public:
  // The threads for `work` row-steps (auto_min: the least work the helper may join).
  int Choose(double work, double auto_min, int threads) {
    adaptive_ = false;
    if (threads > 0 || RolloutThreads() > 0) return RolloutThreadsFor(work, auto_min, threads);
    if (work < auto_min || ParallelSlots() == 1) return 1;
    adaptive_ = true;
    if (backoff_ > 0) {
      --backoff_;
      return 1;
    }
    return single_ > 0 ? ParallelSlots() : 1;  // one measurement alone first
  }
  void Record(int used, double seconds, double work) {
    if (!adaptive_ || work <= 0) return;
    const double per = seconds / work;
    if (used == 1) {
      single_ = single_ > 0 ? 0.75 * single_ + 0.25 * per : per;
    } else if (per > kGain * single_) {
      backoff_ = kBackoff;
    }
  }

 private:
  static constexpr double kGain = 0.8;
  static constexpr int kBackoff = 32;
  bool adaptive_ = false;
  double single_ = 0.0;  // seconds per row-step on one thread (a moving average)
  int backoff_ = 0;
};

struct RolloutScratch {
  ThreadChoice threads;
  // The kernel's records for the current evaluation.
  std::vector<rollout::KernelProgram> programs;
  std::vector<rollout::KernelCost> cost;
  std::vector<double> references;
  std::vector<int32_t> angles;
  std::vector<rollout::KernelBlock> blocks;
  std::array<AlignedBuffer, kMaxParallelSlots> slots;
  std::array<GenericScratch, kMaxParallelSlots> generic;
};

void SetRolloutThreads(int threads) { g_rollout_threads = threads; }
int RolloutThreads() { return g_rollout_threads; }

int RolloutThreadsFor(double work, double auto_min, int threads) {
  if (threads <= 0) threads = g_rollout_threads;
  if (threads > 0) return threads;
  return work >= auto_min ? ParallelSlots() : 1;
}

void ActionTape::Resize(Eigen::Index rows, int horizon, int nu) {
  rows_ = rows;
  horizon_ = horizon;
  nu_ = nu;
  ld_ = (rows + 7) / 8 * 8;
  data_.resize(static_cast<size_t>(ld_) * static_cast<size_t>(horizon) * static_cast<size_t>(nu));
  steps_.resize(static_cast<size_t>(horizon));
  for (int k = 0; k < horizon; ++k) steps_[static_cast<size_t>(k)] = draw(k * nu);
}

Eigen::MatrixXd ActionTape::Sequence(Eigen::Index r) const {
  Eigen::MatrixXd seq(horizon_, nu_);
  for (int k = 0; k < horizon_; ++k) {
    for (int j = 0; j < nu_; ++j) seq(k, j) = at(r, k, j);
  }
  return seq;
}

ActionView ViewOf(const ActionTape& tape) {
  return {tape.steps(), tape.rows(), tape.ld(), tape.horizon(), tape.nu()};
}

void ProjectAngles(const std::vector<AnglePair>& angles, Eigen::MatrixXd* x) {
  for (const AnglePair& a : angles) {
    auto c = x->col(a.cos_index);
    auto s = x->col(a.sin_index);
    for (Eigen::Index i = 0; i < x->rows(); ++i) {
      const double r = std::hypot(c(i), s(i));
      // A state at the origin has no angle; leave it (the cost reads atan2(0, 0) = 0).
      if (r > 0) {
        c(i) /= r;
        s(i) /= r;
      }
    }
  }
}

namespace {

// One evaluation's shared settings.
struct Evaluation {
  const DynamicsModel& model;
  const ControlProblem& problem;
  const Eigen::VectorXd& x0;
  double t0;
  const ActionView& actions;
  const RolloutBatch& batch;
  Integrator integrator;
  bool score = true;                        // accumulate costs (Rollout does not)
  bool last_step = false;                   // also step after the last action (Rollout)
  double* costs = nullptr;                  // rows × copies, column-major
  double* states = nullptr;                 // Rollout: (steps + 1) × nx per output row
  double* terminal = nullptr;               // the state after the last action, column-major
  int64_t terminal_ld = 0;                  // rows × copies
  const rollout::DrawArgs* draw = nullptr;  // draws fused into the kernel (one copy)
  bool draw_normal = false;
};

void CheckShapes(const Evaluation& e) {
  const int nx = e.model.state_dim(), nu = e.model.action_dim();
  if (e.x0.size() != nx) throw Error(ErrorCode::kInternal, "rollout: x0 does not fit the model");
  if (e.actions.horizon > 0 && e.actions.nu != nu) {
    throw Error(ErrorCode::kInternal, "rollout: the actions do not fit the model");
  }
  for (const AnglePair& a : e.problem.angles) {
    if (a.cos_index < 0 || a.cos_index >= nx || a.sin_index < 0 || a.sin_index >= nx) {
      throw Error(ErrorCode::kInternal, "rollout: an angle pair outside the state");
    }
  }
  for (const CostTerm& t : e.problem.cost.terms()) {
    const bool action = t.kind == CostTerm::Kind::kAction;
    const int bound = action ? nu : nx;
    if (t.index < 0 || t.index >= bound ||
        (t.kind == CostTerm::Kind::kAngle && (t.sin_index < 0 || t.sin_index >= nx))) {
      throw Error(ErrorCode::kInternal, "rollout: a cost term outside the state or action");
    }
  }
  const int members = e.model.ensemble_size();
  for (int m : e.batch.members) {
    if (m >= members || (m == kDrawnMember && members == 0) || m < kDrawnMember) {
      throw Error(ErrorCode::kInternal, "rollout: copy member " + std::to_string(m) +
                                            " of a model with " + std::to_string(members) +
                                            " members");
    }
  }
}

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// ---- the generic path ----------------------------------------------------------------------

class GenericRows {
 public:
  GenericRows(const Evaluation& e, int copy, Eigen::Index c0, Eigen::Index n, GenericScratch* g)
      : e_(e), copy_(copy), c0_(c0), n_(n), g_(*g), member_(e.batch.members[copy]) {}

  void Run() {
    const int nu = e_.model.action_dim();
    const int h = e_.actions.horizon;
    const int steps = e_.last_step ? h : h - 1;
    g_.x = e_.x0.transpose().replicate(n_, 1);
    g_.u.resize(n_, nu);
    g_.cost.setZero(n_);
    g_.bad.assign(static_cast<size_t>(n_), 0);
    Record(0, steps);
    for (int k = 0; k < h; ++k) {
      for (int j = 0; j < nu; ++j) {
        const double* p = e_.actions.steps[k] + j * e_.actions.ld + c0_;
        for (Eigen::Index r = 0; r < n_; ++r) g_.u(r, j) = p[r];
      }
      const double t = e_.t0 + static_cast<double>(k) * e_.problem.dt;
      if (e_.score) {
        e_.problem.cost.Accumulate(g_.x, g_.u, t, &g_.cost);
        for (Eigen::Index r = 0; r < n_; ++r) {
          if (!g_.x.row(r).allFinite()) g_.bad[static_cast<size_t>(r)] = 1;
        }
      }
      if (k + 1 == h && !e_.last_step && !e_.terminal) break;
      if (member_ == kDrawnMember) DrawMembers(k);
      Step(t);
      ProjectAngles(e_.problem.angles, &g_.x);
      if (e_.last_step || k + 1 < h) Record(k + 1, steps);
    }
    if (e_.terminal) Terminal();
    if (!e_.costs) return;
    double* out = e_.costs + copy_ * e_.actions.rows + c0_;
    for (Eigen::Index r = 0; r < n_; ++r) {
      const double c = g_.cost(r);
      out[r] = g_.bad[static_cast<size_t>(r)] || !std::isfinite(c) ? kInf : c;
    }
  }

 private:
  void Record(int s, int steps) {
    if (!e_.states) return;
    const int nx = e_.model.state_dim();
    for (Eigen::Index r = 0; r < n_; ++r) {
      double* out = e_.states + ((copy_ * e_.actions.rows + c0_ + r) * (steps + 1) + s) * nx;
      for (int i = 0; i < nx; ++i) out[i] = g_.x(r, i);
    }
  }

  // As the kernel: the state after the last action, which also counts as a state checked.
  void Terminal() {
    const Eigen::Index row0 = copy_ * e_.actions.rows + c0_;
    for (Eigen::Index r = 0; r < n_; ++r) {
      if (!g_.x.row(r).allFinite()) g_.bad[static_cast<size_t>(r)] = 1;
      for (int i = 0; i < e_.model.state_dim(); ++i)
        e_.terminal[i * e_.terminal_ld + row0 + r] = g_.x(r, i);
    }
  }

  void DrawMembers(int k) {
    const int members = e_.model.ensemble_size();
    g_.member.resize(static_cast<size_t>(n_));
    const Eigen::Index row0 = copy_ * e_.actions.rows + c0_;
    for (Eigen::Index r = 0; r < n_; ++r) {
      const uint32_t w =
          e_.batch.member_draws.Word(static_cast<uint32_t>(row0 + r), static_cast<uint32_t>(k));
      g_.member[static_cast<size_t>(r)] = WordToMember(w, members);
    }
  }

  // xdot = f(x, u, t) through this copy's member (or each row's drawn member).
  void Derive(const Eigen::MatrixXd& x, double t, Eigen::MatrixXd* xdot) {
    if (member_ != kDrawnMember) {
      const DynamicsModel& m = member_ == kAggregateMember ? e_.model : e_.model.member(member_);
      m.Derivative(x, g_.u, t, xdot, &g_.model);
      return;
    }
    xdot->resize(n_, e_.model.state_dim());
    for (int m = 0; m < e_.model.ensemble_size(); ++m) {
      g_.rows.clear();
      for (Eigen::Index r = 0; r < n_; ++r) {
        if (g_.member[static_cast<size_t>(r)] == m) g_.rows.push_back(r);
      }
      if (g_.rows.empty()) continue;
      const auto k = static_cast<Eigen::Index>(g_.rows.size());
      g_.xs.resize(k, x.cols());
      g_.us.resize(k, g_.u.cols());
      for (Eigen::Index i = 0; i < k; ++i) {
        g_.xs.row(i) = x.row(g_.rows[static_cast<size_t>(i)]);
        g_.us.row(i) = g_.u.row(g_.rows[static_cast<size_t>(i)]);
      }
      e_.model.member(m).Derivative(g_.xs, g_.us, t, &g_.ys, &g_.model);
      for (Eigen::Index i = 0; i < k; ++i)
        xdot->row(g_.rows[static_cast<size_t>(i)]) = g_.ys.row(i);
    }
  }

  void Step(double t) {
    const double dt = e_.problem.dt;
    if (e_.model.time() == ModelTime::kDiscrete) {
      Derive(g_.x, t, &g_.xdot);
      g_.x = g_.xdot;
    } else if (e_.integrator == Integrator::kEuler) {
      Derive(g_.x, t, &g_.xdot);
      g_.x += dt * g_.xdot;
    } else {
      g_.saved = g_.x;
      Derive(g_.saved, t, &g_.k1);
      g_.x = g_.saved + 0.5 * dt * g_.k1;
      Derive(g_.x, t + 0.5 * dt, &g_.k2);
      g_.x = g_.saved + 0.5 * dt * g_.k2;
      Derive(g_.x, t + 0.5 * dt, &g_.k3);
      g_.x = g_.saved + dt * g_.k3;
      Derive(g_.x, t + dt, &g_.xdot);
      g_.x = g_.saved + (dt / 6.0) * (g_.k1 + 2.0 * g_.k2 + 2.0 * g_.k3 + g_.xdot);
    }
  }

  const Evaluation& e_;
  int copy_;
  Eigen::Index c0_, n_;
  GenericScratch& g_;
  int member_;
};

void RunGeneric(const Evaluation& e, RolloutScratch* s, int threads) {
  const Eigen::Index n = e.actions.rows;
  const int copies = static_cast<int>(e.batch.members.size());
  const int chunks = static_cast<int>((n + kGenericRows - 1) / kGenericRows);
  const double work = static_cast<double>(n) * copies * e.actions.horizon;
  const int used = s->threads.Choose(work, kGenericAutoMin, threads);
  const auto start = std::chrono::steady_clock::now();
  ParallelFor(chunks * copies, used, [&](int item, int slot) {
    const int copy = item / chunks;
    const Eigen::Index c0 = (item % chunks) * kGenericRows;
    GenericRows(e, copy, c0, std::min(kGenericRows, n - c0), &s->generic[static_cast<size_t>(slot)])
        .Run();
  });
  s->threads.Record(used, Seconds(start), work);
}

// ---- the kernel ----------------------------------------------------------------------------

rollout::KernelProgram ProgramOf(const SparseProgram& p) {
  return {p.ops.data(), static_cast<int32_t>(p.ops.size()), p.outputs.data(), p.nonzeros.data()};
}

// The programs (0 the model's own, 1 + m member m's; the union for drawn members), the member
// draws and the slot layout.
void SetPrograms(const Evaluation& e, const KernelForm& form, RolloutScratch* s,
                 rollout::KernelArgs* args) {
  rollout::KernelArgs& a = *args;
  const DynamicsModel& model = e.model;
  const SparseProgram& program = *form.program;
  const int nx = model.state_dim(), nv = program.nv;
  const int members = model.ensemble_size();
  s->programs.clear();
  s->programs.push_back(ProgramOf(program));
  int slot_base = program.slots;
  for (const SparseProgram* p : form.members) {
    s->programs.push_back(ProgramOf(*p));
    slot_base = std::max(slot_base, p->slots);
  }
  a.programs = s->programs.data();
  if (members > 0) {
    a.gather = ProgramOf(*form.union_program);
    slot_base = std::max(slot_base, form.union_program->slots);
    a.table = form.member_table->data();
    a.features = program.features;
    a.table_stride = static_cast<int64_t>(nx + nv * nv) * a.features;
    a.members = members;
    const PhiloxKey key = e.batch.member_draws.Key();
    a.draw_key[0] = key[0];
    a.draw_key[1] = key[1];
    a.draw_plan = e.batch.member_draws.plan;
    a.draw_word3 = e.batch.member_draws.Word3();
  }
  a.slot_base = slot_base;
  a.mass_base = slot_base + 5 * nx;
  a.slots = a.mass_base + nv * nv + 2;
}

// The angle pairs and the cost terms, references sampled at every step.
void SetCost(const Evaluation& e, RolloutScratch* s, rollout::KernelArgs* args) {
  rollout::KernelArgs& a = *args;
  const int nx = e.model.state_dim(), h = e.actions.horizon;
  s->angles.clear();
  for (const AnglePair& p : e.problem.angles) {
    s->angles.push_back(p.cos_index);
    s->angles.push_back(p.sin_index);
  }
  a.angles = s->angles.data();
  a.num_angles = static_cast<int32_t>(e.problem.angles.size());

  s->cost.clear();
  s->references.clear();
  for (const CostTerm& t : e.problem.cost.terms()) {
    rollout::KernelCost c;
    c.weight = t.weight;
    c.target = t.target;
    c.a = t.index;
    switch (t.kind) {
      case CostTerm::Kind::kState:
        c.kind = rollout::KernelCost::kState;
        break;
      case CostTerm::Kind::kStateReference:
        c.kind = rollout::KernelCost::kReference;
        c.b = static_cast<int32_t>(s->references.size()) / std::max(h, 1);
        for (int k = 0; k < h; ++k) {
          s->references.push_back(t.reference(e.t0 + static_cast<double>(k) * e.problem.dt));
        }
        break;
      case CostTerm::Kind::kAngle:
        c.kind = rollout::KernelCost::kAngle;
        c.b = t.sin_index;
        break;
      case CostTerm::Kind::kAction:
        c.kind = rollout::KernelCost::kAction;
        c.a = nx + t.index;
        break;
    }
    s->cost.push_back(c);
  }
  a.cost = s->cost.data();
  a.num_cost = static_cast<int32_t>(s->cost.size());
  a.references = s->references.data();
}

// Every copy's candidates in blocks of kBlockRows rows: the work items.
void SetBlocks(const Evaluation& e, RolloutScratch* s) {
  const Eigen::Index n = e.actions.rows;
  s->blocks.clear();
  const int copies = static_cast<int>(e.batch.members.size());
  for (int copy = 0; copy < copies; ++copy) {
    const int m = e.batch.members[static_cast<size_t>(copy)];
    for (Eigen::Index c0 = 0; c0 < n; c0 += rollout::kBlockRows) {
      rollout::KernelBlock b;
      b.member = m >= 0 ? m + 1 : m == kAggregateMember ? 0 : -1;
      b.rows = static_cast<int32_t>(std::min<Eigen::Index>(rollout::kBlockRows, n - c0));
      b.candidate = c0;
      b.out_row = copy * n + c0;
      b.draw_row = copy * n + c0;
      s->blocks.push_back(b);
    }
  }
}

void RunKernel(const Evaluation& e, const KernelForm& form, nn::KernelIsa isa, RolloutScratch* s,
               int threads) {
  const DynamicsModel& model = e.model;
  const SparseProgram& program = *form.program;
  const int nx = model.state_dim(), h = e.actions.horizon, nv = program.nv;
  if (nv > kKernelMaxVelocities) {
    throw Error(ErrorCode::kInternal, "rollout: the kernel solves nv ≤ 3");
  }
  const Eigen::Index n = e.actions.rows;
  rollout::KernelArgs a;
  a.nx = nx;
  a.nu = model.action_dim();
  a.horizon = h;
  a.last_step = e.last_step;
  a.score = e.score;
  a.step = model.time() == ModelTime::kDiscrete ? rollout::Step::kDiscrete
           : e.integrator == Integrator::kRk4   ? rollout::Step::kRk4
                                                : rollout::Step::kEuler;
  a.dt = e.problem.dt;
  a.x0 = e.x0.data();
  a.nv = nv;
  a.velocities = program.velocities.data();

  SetPrograms(e, form, s, &a);
  SetCost(e, s, &a);
  a.actions = e.actions.steps;
  a.ld = e.actions.ld;
  a.costs = e.costs;
  a.states = e.states;
  a.terminal = e.terminal;
  a.terminal_ld = e.terminal_ld;
  a.draw = e.draw;
  a.draw_normal = e.draw_normal;

  SetBlocks(e, s);
  const int copies = static_cast<int>(e.batch.members.size());
  const rollout::IsaKernels& kernels = KernelsFor(isa);
  const size_t scratch = static_cast<size_t>(a.slots) * rollout::kBlockRows;
  const double work = static_cast<double>(n) * copies * h;
  const int used = s->threads.Choose(work, kKernelAutoMin, threads);
  const auto start = std::chrono::steady_clock::now();
  ParallelFor(static_cast<int>(s->blocks.size()), used, [&](int item, int slot) {
    kernels.run(a, &s->blocks[static_cast<size_t>(item)], 1,
                s->slots[static_cast<size_t>(slot)].Get(scratch));
  });
  s->threads.Record(used, Seconds(start), work);
}

void Run(const Evaluation& e, const RolloutOptions& options, RolloutWorkspace* ws) {
  CheckShapes(e);
  if (!ws->scratch) ws->scratch = std::make_shared<RolloutScratch>();
  const KernelForm* form = e.model.kernel_form();
  const bool kernel = options.path == RolloutPath::kKernel ||
                      (options.path == RolloutPath::kAuto && form != nullptr);
  if (kernel && form == nullptr) {
    throw Error(ErrorCode::kInternal, "rollout: the kernel path needs a sparse model");
  }
  if (kernel) {
    RunKernel(e, *form, options.isa.value_or(nn::ActiveKernelIsa()), ws->scratch.get(),
              options.threads);
  } else {
    RunGeneric(e, ws->scratch.get(), options.threads);
  }
}

}  // namespace

void EvaluateBatch(const DynamicsModel& model, const ControlProblem& problem,
                   const Eigen::VectorXd& x0, double t0, const ActionView& actions,
                   const RolloutBatch& batch, const RolloutOptions& options, Eigen::MatrixXd* costs,
                   RolloutWorkspace* workspace, Eigen::MatrixXd* terminal) {
  const Eigen::Index copies = static_cast<Eigen::Index>(batch.members.size());
  costs->setZero(actions.rows, copies);
  if (terminal) terminal->setZero(actions.rows * copies, model.state_dim());
  if (actions.rows == 0 || copies == 0 || actions.horizon == 0) return;
  Evaluation e{model, problem, x0, t0, actions, batch, options.integrator};
  e.costs = costs->data();
  if (terminal) {
    e.terminal = terminal->data();
    e.terminal_ld = terminal->rows();
  }
  Run(e, options, workspace);
}

void DrawAndEvaluate(const DynamicsModel& model, const ControlProblem& problem,
                     const Eigen::VectorXd& x0, double t0, const TapeDraws& draws, ActionTape* tape,
                     const RolloutBatch& batch, const RolloutOptions& options,
                     Eigen::MatrixXd* costs, RolloutWorkspace* workspace,
                     Eigen::MatrixXd* terminal) {
  const KernelForm* form = model.kernel_form();
  const bool kernel = options.path == RolloutPath::kKernel ||
                      (options.path == RolloutPath::kAuto && form != nullptr);
  const nn::KernelIsa isa = options.isa.value_or(nn::ActiveKernelIsa());
  if (!kernel || form == nullptr || batch.members.size() != 1) {
    if (draws.mean != nullptr) {
      DrawNormal(draws.stream, *draws.mean, *draws.stddev, problem, tape, isa, options.threads);
    } else {
      DrawUniform(draws.stream, problem, tape, isa, options.threads);
    }
    EvaluateBatch(model, problem, x0, t0, ViewOf(*tape), batch, options, costs, workspace,
                  terminal);
    return;
  }
  costs->setZero(tape->rows(), 1);
  if (terminal) terminal->setZero(tape->rows(), model.state_dim());
  DrawStorage storage;
  const rollout::DrawArgs d = MakeDrawArgs(draws, problem, tape, &storage);
  if (tape->rows() == 0 || tape->horizon() == 0) return;
  const ActionView view = ViewOf(*tape);
  Evaluation e{model, problem, x0, t0, view, batch, options.integrator};
  e.costs = costs->data();
  e.draw = &d;
  e.draw_normal = draws.mean != nullptr;
  if (terminal) {
    e.terminal = terminal->data();
    e.terminal_ld = terminal->rows();
  }
  Run(e, options, workspace);
}

void AddTerminalCosts(const TerminalCost& terminal, const Eigen::MatrixXd& states,
                      Eigen::Ref<Eigen::VectorXd> costs, Eigen::VectorXd* scratch) {
  terminal.Evaluate(states, scratch);
  if (scratch->size() != costs.size()) {
    throw Error(ErrorCode::kInternal, "terminal cost: one value per state");
  }
  for (Eigen::Index i = 0; i < costs.size(); ++i) {
    const double c = costs(i) + (*scratch)(i);
    costs(i) = std::isfinite(c) ? c : kInf;
  }
}

void EvaluateSequences(const DynamicsModel& model, const ControlProblem& problem,
                       const Eigen::VectorXd& x0, double t0,
                       const std::vector<Eigen::MatrixXd>& actions, Eigen::VectorXd* costs,
                       RolloutWorkspace* workspace, Integrator integrator,
                       Eigen::MatrixXd* terminal) {
  const Eigen::Index n = actions.empty() ? 0 : actions[0].rows();
  std::vector<const double*> steps;
  for (const Eigen::MatrixXd& a : actions) {
    if (a.rows() != n || a.cols() != actions[0].cols()) {
      throw Error(ErrorCode::kInternal, "EvaluateSequences: every step needs n × nu actions");
    }
    steps.push_back(a.data());
  }
  ActionView view{steps.data(), n, n, static_cast<int>(actions.size()),
                  actions.empty() ? 0 : static_cast<int>(actions[0].cols())};
  RolloutBatch batch;
  batch.members = {kAggregateMember};
  RolloutOptions options;
  options.integrator = integrator;
  Eigen::MatrixXd c;
  EvaluateBatch(model, problem, x0, t0, view, batch, options, &c, workspace, terminal);
  *costs = c.col(0);
}

Eigen::MatrixXd Rollout(const DynamicsModel& model, const ControlProblem& problem,
                        const Eigen::VectorXd& x0, double t0, const Eigen::MatrixXd& u,
                        Integrator integrator) {
  const int nx = model.state_dim();
  const int h = static_cast<int>(u.rows());
  std::vector<const double*> steps(static_cast<size_t>(h));
  for (int k = 0; k < h; ++k) steps[static_cast<size_t>(k)] = u.data() + k;
  const ActionView view{steps.data(), 1, u.rows(), h, static_cast<int>(u.cols())};
  RolloutBatch batch;
  batch.members = {kAggregateMember};
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> states(h + 1, nx);
  states.row(0) = x0.transpose();
  if (h > 0) {
    Evaluation e{model, problem, x0, t0, view, batch, integrator};
    e.score = false;
    e.last_step = true;
    e.states = states.data();
    RolloutOptions options;
    options.integrator = integrator;
    options.threads = 1;
    RolloutWorkspace ws;
    Run(e, options, &ws);
  }
  return states;
}

}  // namespace sindyrl
