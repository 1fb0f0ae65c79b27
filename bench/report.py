#!/usr/bin/python3
"""Writes docs/performance.md from one run of scripts/bench.sh: the core benchmarks (Google
Benchmark JSON), the NumPy peers' timings on the same data, the HTTP benchmarks, and the prose
in bench/performance_template.md ({{NAME}} placeholders are filled from this file's tables).
Prints the ratios to stdout as well.

  report.py --results DIR --template FILE --out FILE --commit TEXT --flags TEXT
"""

import argparse
import datetime
import json
import os
import re
import sys


def load(path):
    with open(path) as f:
        return json.load(f)


# ---- the core benchmarks --------------------------------------------------------------------

UNIT = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def core_results(path):
    """name (without Google Benchmark's suffixes) → dict with seconds and the counters."""
    out = {}
    for b in load(path)["benchmarks"]:
        if b.get("run_type", "iteration") != "iteration" or b.get("error_occurred"):
            continue  # aggregates; skipped runs (e.g. an NN kernel path this CPU lacks)
        wall = b["name"].endswith("/real_time")
        name = re.sub(r"(/iterations:\d+)?(/real_time)?$", "", b["name"])
        entry = dict(b)
        # CPU time of the measuring thread for single-threaded runs (robust on a shared
        # machine), wall time for the ones marked real_time (two threads, the clock probe).
        entry["seconds"] = (b["real_time"] if wall else b["cpu_time"]) * UNIT[b["time_unit"]]
        entry["wall"] = wall
        out[name] = entry
    return out


def fmt_time(seconds):
    if seconds is None:
        return "–"
    if seconds >= 1.0:
        return f"{seconds:.2f} s"
    if seconds >= 1e-3:
        return f"{seconds * 1e3:.3g} ms"
    return f"{seconds * 1e6:.3g} µs"


def fmt_ms(ms):
    return "–" if ms is None else f"{ms:.3f} ms"


def ratio(peer, ours):
    return None if not peer or not ours else peer / ours


def fmt_ratio(r):
    return "–" if r is None else f"{r:.1f}×" if r >= 10 else f"{r:.2f}×"


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


class Report:
    def __init__(self, results_dir, commit, flags):
        self.core = core_results(os.path.join(results_dir, "core.json"))
        self.context = load(os.path.join(results_dir, "core.json"))["context"]
        self.peers = load(os.path.join(results_dir, "peers.json"))
        self.manifest = load(os.path.join(results_dir, "data", "manifest.json"))
        http_path = os.path.join(results_dir, "http.json")
        self.http = load(http_path)["results"] if os.path.exists(http_path) else {}
        # The per-ISA runs (scripts/bench.sh runs isa/* once per SINDYRL_KERNEL value).
        self.isa = {}
        for path in ("baseline", "avx2", "avx512"):
            f = os.path.join(results_dir, f"isa_{path}.json")
            if os.path.exists(f):
                self.isa[path] = core_results(f)
        # The dyna policies (sindyrl_bench_policy) and their PyTorch peer, when run.
        policy_path = os.path.join(results_dir, "policy.json")
        self.policy = core_results(policy_path) if os.path.exists(policy_path) else {}
        torch_path = os.path.join(results_dir, "torch.json")
        self.torch = load(torch_path) if os.path.exists(torch_path) else {}
        # The mechanical systems' refits (sindyrl_bench_fit), when run.
        fit_path = os.path.join(results_dir, "fit.json")
        self.mech = core_results(fit_path) if os.path.exists(fit_path) else {}
        self.commit, self.flags = commit, flags
        self.ghz = self.core.get("clock/probe", {}).get("GHz", 0)  # the counter is in GHz
        self.cpu = self.cpuinfo()
        self.targets = []  # (what, ours, reference, target, met)

    def cpuinfo(self):
        model, flags = "unknown", set()
        try:
            with open("/proc/cpuinfo") as f:
                for line in f:
                    if line.startswith("model name") and model == "unknown":
                        model = line.split(":", 1)[1].strip()
                    if line.startswith("flags") and not flags:
                        flags = set(line.split(":", 1)[1].split())
        except OSError:
            pass
        return {"model": model, "flags": flags, "cores": os.cpu_count()}

    def run_date(self):
        """When the core benchmarks started (Google Benchmark's context), in UTC."""
        try:
            d = datetime.datetime.fromisoformat(self.context["date"])
            return d.astimezone(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        except (KeyError, ValueError):
            return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")

    def t(self, name):
        return self.core.get(name, {}).get("seconds")

    def counter(self, name, key):
        return self.core.get(name, {}).get(key)

    # ---- peaks ----

    def peaks(self):
        """Flop/cycle of the code as compiled (baseline x86-64: SSE2, 2 doubles, separate
        multiply and add) and of the ISA the core has."""
        f = self.cpu["flags"]
        compiled = 8  # 2 mulpd + 2 addpd per cycle on Zen's four FP pipes, 2 lanes each
        if "avx512f" in f and "fma" in f:
            isa, isa_name = 32, "AVX-512 FMA: 2 pipes × 8 lanes × 2"
        elif "avx2" in f and "fma" in f:
            isa, isa_name = 16, "AVX2 FMA: 2 pipes × 4 lanes × 2"
        else:
            isa, isa_name = compiled, "SSE2"
        return compiled, isa, isa_name

    def kernel_path(self):
        """The path every run-time dispatched kernel takes (common/nn/kernel_isa.cpp), as the
        rollout benchmarks' label records it; else inferred from the flags and SINDYRL_KERNEL."""
        label = self.core.get("rollout/pendulum/1000x30", {}).get("label")
        if label in ("baseline", "avx2", "avx512"):
            return label
        f = self.cpu["flags"]
        has = {"baseline": True, "avx2": "avx2" in f and "fma" in f,
               "avx512": "avx512f" in f and "avx2" in f and "fma" in f}
        env = os.environ.get("SINDYRL_KERNEL") or os.environ.get("SINDYRL_NN_KERNEL", "")
        if has.get(env):
            return env
        return "avx512" if has["avx512"] else "avx2" if has["avx2"] else "baseline"

    def nn_kernel_path(self):
        return self.kernel_path()

    @staticmethod
    def path_peak(path):
        """Double flop/cycle of a rollout kernel path: baseline SSE2 without FMA (two multiply and
        two add pipes, 2 doubles each), AVX2 and AVX-512 with two FMA pipes."""
        return {"baseline": 8, "avx2": 16, "avx512": 32}[path]

    def float_peaks(self, path):
        """Float32 flop/cycle of an NN kernel path (two multiply and two add pipes × its float
        lanes, no FMA: the kernel keeps them separate) and of the ISA (twice its double lanes)."""
        lanes = {"baseline": 4, "avx2": 8, "avx512": 16}[path]
        return 4 * lanes, 2 * self.peaks()[1]

    def gflops_cells(self, name, nn_path=None):
        """GFLOP/s and "of peak": double SSE2 as compiled / the ISA's double FMA peak; for the NN
        (nn_path: the kernel path the benchmark ran) the float32 peaks of float_peaks."""
        g = self.counter(name, "GFLOP/s")
        if not g or not self.ghz:
            return ["–", "–"]
        compiled, isa = self.float_peaks(nn_path) if nn_path else self.peaks()[:2]
        return [f"{g:.2f}", f"{100 * g / (compiled * self.ghz):.0f}% / {100 * g / (isa * self.ghz):.0f}%"]

    # ---- sections ----

    def machine(self):
        compiled, isa, isa_name = self.peaks()
        f = self.cpu["flags"]
        has = ", ".join(x for x in ("sse4_2", "avx", "avx2", "fma", "avx512f") if x in f)
        return "\n".join([
            f"- Run: {self.run_date()}; commit `{self.commit}`.",
            f"- CPU: {self.cpu['model']}, {self.cpu['cores']} cores; flags include {has}. "
            f"Measured clock (a chain of dependent adds): {self.ghz:.2f} GHz.",
            f"- Compiler flags: `{self.flags}` (no `-march`: baseline x86-64, SSE2, no FMA; the "
            f"rollout and NN kernels are compiled per instruction set, -O3, and chosen at run time: "
            f"path `{self.kernel_path()}` here).",
            f"- Peak assumed per core: {compiled} DP flop/cycle for the code as compiled (SSE2: two "
            f"multiply and two add pipes, 2 doubles each) = {compiled * self.ghz:.1f} GFLOP/s; "
            f"{isa} flop/cycle for the ISA ({isa_name}) = {isa * self.ghz:.1f} GFLOP/s.",
            self.nn_peak_line(),
            f"- NumPy {self.peers['numpy']} on Python {self.peers['python']}, BLAS: "
            f"{', '.join(sorted(set(self.peers.get('blas', [])))) or 'unknown'} (Debian's reference "
            f"BLAS/LAPACK, single-threaded), `/usr/bin/python3`.",
            f"- Load average at the start of the core run: "
            f"{', '.join(f'{x:.2f}' for x in self.context.get('load_avg', []))} (the machine is shared).",
        ])

    def nn_peak_line(self):
        path = self.nn_kernel_path()
        kernel, isa = self.float_peaks(path)
        lanes = kernel // 4
        return (f"- NN model (‡ rows): a float32 layer kernel, path `{path}` on this CPU (as "
                f"`nn/kernel_isa.cpp` picks it; SINDYRL_KERNEL forces another). "
                f"Peak assumed: {kernel} float flop/cycle for that path (two multiply and two add "
                f"pipes, {lanes} floats each, no FMA) = {kernel * self.ghz:.1f} GFLOP/s; {isa} for "
                f"the ISA with FMA (twice the double lanes) = {isa * self.ghz:.1f} GFLOP/s; the "
                f"baseline path: 16 (SSE2, 4 floats).")

    def fit_table(self):
        rows = []
        peers = {p["name"]: p for p in self.peers["fits"]}
        for case in self.manifest["fits"]:
            n = case["name"]
            p = peers.get(n, {})
            exact, gram, solve = self.t(f"fit/exact/{n}"), self.t(f"fit/gram_from_data/{n}"), self.t(f"fit/gram_solve/{n}")
            path = "Gram" if self.counter(f"fit/gram_from_data/{n}", "gram_path") else "exact"
            rows.append([
                n.replace("x", " × "), fmt_time(exact), fmt_time(gram) + f" ({path})", fmt_time(solve),
                fmt_time(p.get("seconds")), fmt_ratio(ratio(p.get("seconds"), exact)),
                fmt_ratio(ratio(p.get("seconds"), gram)),
                f"{case['condition']:.3g}",
                f"{p.get('diff_exact', float('nan')):.1e} / " + (f"{p['diff_gram']:.1e}" if p.get("diff_gram") is not None else "–"),
                f"{p.get('threshold_margin', float('nan')):.3g}",
            ])
            if n == "200000x20":
                diff = max(p.get("diff_exact", 1), p.get("diff_gram") or 0)
                r = ratio(p.get("seconds"), gram)
                self.targets.append(("fit 200,000 × 20 vs NumPy STLSQ, Ξ equal to 1e-9",
                                     f"{fmt_time(gram)} ({path} path), max scaled ΔΞ {diff:.1e}",
                                     f"NumPy {fmt_time(p.get('seconds'))}", fmt_ratio(r), "≥ 10×, ΔΞ ≤ 1e-9",
                                     r is not None and r >= 10 and diff <= 1e-9))
        header = ["rows × features", "exact (QR/COD)", "statistics + solve", "solve only",
                  "NumPy peer", "peer / exact", "peer / ours", "κ(Ĝ)", "ΔΞ exact / Gram", "threshold margin"]
        return table(header, rows)

    def mechanical_fit_table(self):
        """The mass-matrix refit beside explicit degree 3 (sindyrl_bench_fit), 2,000 transitions."""
        if not self.mech:
            return "(the mechanical refit benchmarks were not run)"
        rows = []
        for system in ("cartpole", "cart-double-pendulum"):
            now = self.mech.get(f"refit/mechanical/{system}", {})
            before = self.mech.get(f"refit/mechanical/{system}/rows", {})
            if not now:
                continue
            r = now.get("ratio")
            rows.append([system, int(now.get("features_explicit3", 0)), int(now.get("row_columns_mass_matrix", 0)),
                         fmt_ms(now.get("explicit3_ms")), fmt_ms(now.get("mass_matrix_ms")), fmt_ratio(r),
                         fmt_ms(before.get("mass_matrix_ms")), fmt_ratio(before.get("ratio")),
                         f"{fmt_ms(now.get('ingest25_explicit3_ms'))} / {fmt_ms(now.get('ingest25_mass_matrix_ms'))}"])
            if system == "cart-double-pendulum":
                self.targets.append(("mass-matrix refit vs explicit degree 3, cart-double-pendulum, 2,000 transitions",
                                     fmt_ms(now.get("mass_matrix_ms")), f"explicit {fmt_ms(now.get('explicit3_ms'))}",
                                     fmt_ratio(r), "≤ 2×", r is not None and r <= 2))
        header = ["system", "explicit features", "mass-matrix row columns", "explicit refit", "mass-matrix refit",
                  "ratio", "before: from the rows", "ratio before", "ingest of 25, explicit / mass-matrix"]
        return table(header, rows)

    def per_row_step(self, name, rows, horizon, copies=1):
        t = self.t(name)
        return None if not t else t / (rows * copies * (horizon - 1))

    def plan_table(self):
        rows = []
        peer = {(p["population"], p["horizon"]): p["seconds"] for p in self.peers["plans"]}
        nn_path = self.nn_kernel_path()
        for model in ("pendulum", "oscillator", "pendulum-nn", "oscillator-nn"):
            nn = model.endswith("-nn")
            sizes = [(500, 20)] if nn else [(500, 20), (1000, 30), (4000, 30)]
            for n, h in sizes:
                key = f"{model}/{n}x{h}"
                rs, cem = self.t(f"plan/rs/{key}"), self.t(f"plan/cem/{key}")
                ps = peer.get((n, h)) if model == "pendulum" else None
                r = ratio(ps, rs)
                step = self.per_row_step(f"rollout/{key}", n, h)
                rows.append([model + (" ‡" if nn else ""), f"{n} × {h}", fmt_time(rs), fmt_time(cem),
                             fmt_time(ps), fmt_ratio(r), fmt_time(self.t(f"rollout/{key}")),
                             "–" if step is None else f"{step * 1e9:.2f} ns",
                             *self.gflops_cells(f"rollout/{key}", nn_path if nn else None)])
                if model == "pendulum" and (n, h) == (1000, 30):
                    self.targets.append(("plan, random shooting 1,000 × 30, pendulum, vs NumPy peer",
                                         fmt_time(rs), f"NumPy {fmt_time(ps)}", fmt_ratio(r), "≥ 20×",
                                         r is not None and r >= 20))
                    plan_step = self.per_row_step(f"plan/rs/{key}", n, h)
                    g = self.counter(f"rollout/{key}", "GFLOP/s")
                    peak = self.path_peak(self.kernel_path()) * self.ghz if self.ghz else None
                    of_peak = f", {100 * g / peak:.1f}% of the `{self.kernel_path()}` peak" if g and peak else ""
                    ours = "–" if plan_step is None else f"{plan_step * 1e9:.2f} ns"
                    if step is not None:
                        ours += f" (the kernel alone {step * 1e9:.2f} ns{of_peak})"
                    self.targets.append(("the same, in ns per rollout row-step (the whole plan / row-steps)",
                                         ours, "–", "–", "≤ 3 ns", plan_step is not None and plan_step <= 3e-9))
                    c_ratio = ratio(cem, rs)
                    per = None if c_ratio is None else c_ratio / 5
                    self.targets.append(("CEM, pendulum, 1,000 × 30 × 5 iterations, per rollout vs random shooting",
                                         fmt_time(cem), f"RS {fmt_time(rs)}",
                                         "–" if per is None else f"{per:.2f}×", "≤ 1.2×",
                                         per is not None and per <= 1.2))
                if model == "oscillator" and (n, h) == (1000, 30):
                    self.targets.append(("oscillator 1,000 × 30 (random shooting)", fmt_time(rs), "–", "–",
                                         "≤ 30 µs", rs is not None and rs <= 30e-6))
        ens, one = self.t("plan/rs/pendulum-ensemble/tsinf20/1000x30"), self.t("plan/rs/pendulum-member/1000x30")
        if ens and one:
            r = ratio(ens, one)
            self.targets.append(("ensemble of 20, tsinf with 20 particles, 1,000 × 30, vs one member",
                                 fmt_time(ens), f"one member {fmt_time(one)}", fmt_ratio(r), "≤ 25×",
                                 r is not None and r <= 25))
            rows.append(["pendulum, ensemble of 20, tsinf 20 (20 copies)", "1000 × 30", fmt_time(ens), "–", "–", "–",
                         "–", f"{ens / (20 * 1000 * 29) * 1e9:.2f} ns (plan)", "–", "–"])
            rows.append(["pendulum, one member of it", "1000 × 30", fmt_time(one), "–", "–", "–", "–",
                         f"{one / (1000 * 29) * 1e9:.2f} ns (plan)", "–", "–"])
        header = ["model", "population × horizon", "random shooting", "CEM (5 iterations)",
                  "NumPy peer (RS)", "peer / ours", "rollout kernel", "per row-step", "kernel GFLOP/s",
                  "of peak (compiled / ISA)"]
        return table(header, rows)

    def isa_table(self):
        """The same benchmarks on each path, forced with SINDYRL_KERNEL."""
        if not self.isa:
            return "(the per-ISA runs were not made)"
        rows = []
        for path in ("baseline", "avx2", "avx512"):
            res = self.isa.get(path)
            if not res:
                continue
            ran = res.get("isa/rollout/pendulum/1000x30", {}).get("label", "?")
            if ran != path:
                rows.append([f"`{path}`", f"not on this CPU (ran `{ran}`)"] + ["–"] * 8)
                continue
            cells = [f"`{path}`"]
            for model in ("pendulum", "oscillator"):
                t = res.get(f"isa/rollout/{model}/1000x30", {}).get("seconds")
                g = res.get(f"isa/rollout/{model}/1000x30", {}).get("GFLOP/s")
                step = None if not t else t / (1000 * 29)
                cells += [fmt_time(t), "–" if step is None else f"{step * 1e9:.2f} ns",
                          "–" if step is None or not self.ghz else f"{step * self.ghz * 1e9:.1f}",
                          "–" if not g or not self.ghz else f"{100 * g / (self.path_peak(path) * self.ghz):.1f}%"]
            rs = res.get("isa/plan/rs/pendulum/1000x30", {}).get("seconds")
            cem = res.get("isa/plan/cem/pendulum/1000x30", {}).get("seconds")
            cells += [fmt_time(rs), "–" if not rs or not cem else f"{cem / rs / 5:.2f}×"]
            rows.append(cells)
        return table(["path", "rollout pendulum 1,000 × 30", "per row-step", "cycles per row-step",
                      "of the path's peak", "rollout oscillator 1,000 × 30", "per row-step",
                      "cycles per row-step", "of the path's peak", "plan RS pendulum",
                      "CEM per rollout / RS"], rows)

    def model_table(self):
        rows = []
        nn_path = self.nn_kernel_path()
        for model, name, path in (("pendulum-nn ‡", "model/pendulum-nn/1000", nn_path),
                                  ("pendulum-nn ‡, baseline path", "model/pendulum-nn/1000/baseline",
                                   "baseline")):
            rows.append([model, fmt_time(self.t(name)), *self.gflops_cells(name, path)])
        return table(["model", "1,000-row evaluation of the network", "GFLOP/s", "of peak (compiled / ISA)"], rows)

    def two_thread_table(self):
        rows = []
        for key in ("rs/pendulum/500x20", "rs/pendulum/1000x30", "rs/pendulum/4000x30",
                    "cem/pendulum/500x20", "cem/pendulum/1000x30", "cem/pendulum/4000x30",
                    "rs/pendulum-ensemble/tsinf20/1000x30",
                    "rs/pendulum-nn/500x20", "rs/oscillator-nn/500x20"):
            one = self.core.get(f"plan/{key}", {})
            two = self.core.get(f"plan2t/{key}", {})
            if not one or not two:
                continue
            one_wall = one["real_time"] * UNIT[one["time_unit"]]
            rows.append([key.replace("/", " ", 1).replace("x", " × "), fmt_time(one_wall), fmt_time(two["seconds"]),
                         fmt_ratio(ratio(one_wall, two["seconds"]))])
        return table(["planner, model, population × horizon", "one thread (wall)",
                      "default: both cores when it pays (wall)", "speed-up"], rows)

    def nn_plan_table(self):
        """Planning with the NN against SINDy on the same problem, and the ≤ 10× target."""
        rows = []
        for label, sindy, nn, target in (
                ("pendulum", "plan/rs/pendulum/500x20", "plan/rs/pendulum-nn/500x20", True),
                ("oscillator", "plan/rs/oscillator/500x20", "plan/rs/oscillator-nn/500x20", True),
                ("pendulum, NN on the baseline x86-64 path", "plan/rs/pendulum/500x20",
                 "plan/rs/pendulum-nn/500x20/baseline", False)):
            s, n = self.t(sindy), self.t(nn)
            r = ratio(n, s)
            rows.append([f"{label} (`{sindy}` vs `{nn}`)", fmt_time(s), fmt_time(n), fmt_ratio(r)])
            if target:
                self.targets.append((f"NN planning vs SINDy, random shooting 500 × 20, {label}",
                                     fmt_time(n), f"SINDy {fmt_time(s)}", fmt_ratio(r), "≤ 10×",
                                     r is not None and r <= 10))
        return table(["planning, random shooting 500 × 20 (one thread, CPU time)", "SINDy", "NN",
                      "NN / SINDy"], rows)

    def nn_act_table(self):
        s, n = self.http.get("act_1client_500x20"), self.http.get("act_1client_500x20_nn")
        if not s or not n:
            return "(the NN act scenario was not run)"
        rows = []
        for label, part in (("act over HTTP, p50", "http"), ("in process (`Session::Act`), p50", "in_process")):
            a, b = s[part]["p50_ms"], n[part]["p50_ms"]
            rows.append([label, fmt_ms(a), fmt_ms(b), fmt_ratio(ratio(b, a))])
        rows.append(["HTTP p50 − in-process p50", fmt_ms(s["overhead_p50_ms"]),
                     fmt_ms(n["overhead_p50_ms"]), "–"])
        return table([f"pendulum session, {s['population']} × {s['horizon']}, one client (wall)",
                      "SINDy", "NN", "NN / SINDy"], rows)

    def nn_kernel_line(self):
        name = "model/pendulum-nn/1000"
        t, g = self.t(name), self.counter(name, "GFLOP/s")
        tb = self.t(name + "/baseline")
        if not t or not g or not self.ghz:
            return "(the NN model benchmark was not run)"
        path = self.nn_kernel_path()
        per_cycle = g / 2 / self.ghz  # multiply-adds per cycle
        peak = self.float_peaks(path)[0] / 2
        return (f"A 1,000-row evaluation of the 4-64-64-3 network takes {fmt_time(t)} on the "
                f"`{path}` path ({fmt_time(tb)} on the baseline path): {g / 2:.0f} G multiply-adds/s, "
                f"about {per_cycle:.0f} per cycle at the measured clock, against {peak:.0f} per cycle "
                f"for the path without FMA.")

    def libm_line(self):
        ops = self.peers.get("ops_1000", {})
        ours = {k: self.t(f"libm/{k}/1000") for k in ("atan2", "hypot", "multiply")}
        theirs = {"atan2": ops.get("arctan2"), "hypot": ops.get("hypot"), "multiply": ops.get("multiply")}
        cells = []
        for k in ("atan2", "hypot", "multiply"):
            a, b = ours[k], theirs[k]
            cells.append(f"{k}: ours {a * 1e6:.2f} µs, NumPy {b * 1e6:.2f} µs" if a and b else f"{k}: –")
        return "Per 1,000-element call (values in [−1, 1]): " + "; ".join(cells) + "."

    def plan_check(self):
        c = self.peers.get("plan_check", {})
        return (f"The peer evaluated our {c.get('population')} × {c.get('horizon')} sequences to costs within "
                f"{c.get('max_rel_cost_diff', float('nan')):.1e} (relative) of ours and picked the same sequence: "
                f"{'yes' if c.get('same_argmin') else 'NO'}.")

    def http_tables(self):
        h = self.http
        if not h:
            return "(the HTTP benchmarks were not run)"
        parts = []
        rows = []
        for key in ("act_1client_500x20", "act_1client_500x20_nn", "act_1client_100x10",
                    "act_1client_1000x30"):
            r = h.get(key)
            if not r:
                continue
            nn = r.get("model") == "nn"
            rows.append([f"{r['population']} × {r['horizon']}" + (", NN" if nn else ""), fmt_ms(r["http"]["p50_ms"]), fmt_ms(r["http"]["p99_ms"]),
                         fmt_ms(r["in_process"]["p50_ms"]), fmt_ms(r["in_process"]["p99_ms"]),
                         fmt_ms(r["overhead_p50_ms"]), fmt_ms(r["healthz"]["p50_ms"])])
            if key in ("act_1client_500x20", "act_1client_100x10"):
                o = r["overhead_p50_ms"]
                self.targets.append((f"act over HTTP p50 − in-process plan p50, {r['population']} × {r['horizon']}",
                                     fmt_ms(o), f"in process {fmt_ms(r['in_process']['p50_ms'])}", "–", "≤ 0.05 ms", o <= 0.05))
        parts.append("Act, one client:\n\n" + table(["population × horizon", "HTTP p50", "HTTP p99", "in-process p50", "in-process p99",
                            "p50 overhead", "GET /healthz p50"], rows))
        rows = []
        for key in ("act_8clients_100x10", "act_8clients_500x20"):
            r = h.get(key)
            if not r:
                continue
            lat = r["latency"]
            rows.append([f"{r['population']} × {r['horizon']}", f"{r['acts_per_second']:.0f}", fmt_ms(lat["p50_ms"]),
                         fmt_ms(lat["p99_ms"]), fmt_ms(lat["max_ms"]), lat["over_20ms"], lat["count"]])
            if key == "act_8clients_100x10":
                ok = r["acts_per_second"] >= 20000 and lat["p99_ms"] <= 2 and lat["max_ms"] <= 20
                self.targets.append(("8 concurrent clients, 100 × 10, on 2 cores",
                                     f"{r['acts_per_second']:.0f} act/s, p99 {lat['p99_ms']:.2f} ms, max {lat['max_ms']:.2f} ms",
                                     "–", "–", "≥ 20,000 act/s, p99 ≤ 2 ms, max ≤ 20 ms", ok))
        parts.append("Act, eight concurrent clients (3 s):\n\n" + table(["population × horizon", "act/s (8 clients)", "p50", "p99", "max", "over 20 ms", "requests"], rows))
        rows = []
        for key in ("ingest_batch1", "ingest_batch1000"):
            r = h.get(key)
            if not r:
                continue
            rows.append([r["batch"], f"{r['transitions_per_second']:.0f}", fmt_ms(r["request"]["p50_ms"]),
                         fmt_ms(r["request"]["p99_ms"]), r["refits"], r["transitions"], r["body_bytes"]])
            if r["batch"] == 1000:
                self.targets.append(("ingest, batches of 1,000", f"{r['transitions_per_second']:.0f} transitions/s",
                                     "–", "–", "≥ 1,000,000/s", r["transitions_per_second"] >= 1000000))
        parts.append("Ingest, one client, one session (refit every 25 on a window of 400):\n\n" + table(["batch", "transitions/s", "request p50", "request p99", "refits triggered",
                            "transitions", "body bytes"], rows))
        r = h.get("refit_200k")
        if r:
            parts.append("Refit of the whole buffer:\n\n" + table(["transitions", "features", "refit round trip p50", "p99", "fit itself (server's fit.seconds)"],
                               [[r["transitions"], r["features"], fmt_ms(r["round_trip"]["p50_ms"]),
                                 fmt_ms(r["round_trip"]["p99_ms"]), fmt_time(r["fit_seconds"])]]))
        r = h.get("memory")
        if r:
            parts.append("Memory of a fresh daemon:\n\n" + table(["sessions", "transitions each", "resident (VmRSS)", "peak (VmHWM)", "at start",
                                "bytes per transition", "bytes per session", "fill time"],
                               [[r["sessions"], r["transitions_per_session"], f"{r['rss_mib']:.0f} MiB",
                                 f"{r['hwm_mib']:.0f} MiB", f"{r['rss_start_mib']:.0f} MiB",
                                 f"{r['bytes_per_transition']:.0f}", f"{r['bytes_per_session']:.0f}",
                                 f"{r['seconds']:.1f} s"]]))
            if r["sessions"] >= 1000:
                self.targets.append(("memory, 1,000 sessions × 10,000 transitions", f"{r['rss_mib']:.0f} MiB resident",
                                     "–", "–", "< 1,024 MiB", r["rss_mib"] < 1024))
        return "\n\n".join(parts)

    def scaling_tables(self):
        parts = []
        rows = [[n, fmt_time(self.t(f"scale/population/pendulum/{n}x30")),
                 fmt_time((self.t(f"scale/population/pendulum/{n}x30") or 0) / (n * 29) if self.t(f"scale/population/pendulum/{n}x30") else None)]
                for n in (100, 250, 500, 1000, 2000, 4000, 8000)]
        parts.append("Population (pendulum, random shooting, horizon 30):\n\n" + table(["population", "act (plan)", "per row-step"], rows))
        rows = [[h, fmt_time(self.t(f"scale/horizon/pendulum/1000x{h}")),
                 fmt_time((self.t(f"scale/horizon/pendulum/1000x{h}") or 0) / (1000 * max(h - 1, 1)) if self.t(f"scale/horizon/pendulum/1000x{h}") else None)]
                for h in (5, 10, 20, 30, 60, 120)]
        parts.append("Horizon (pendulum, random shooting, population 1,000):\n\n" + table(["horizon", "act (plan)", "per row-step"], rows))
        rows = []
        for d in (1, 2, 3, 4):
            name = f"scale/features/pendulum/degree{d}"
            rows.append([d, int(self.counter(name, "features") or 0), fmt_time(self.t(name))])
        parts.append("Features (pendulum, random shooting 1,000 × 30, polynomial degree d of 4 variables):\n\n" +
                     table(["degree", "features", "act (plan)"], rows))
        rows = []
        for w in (400, 2000, 20000, 200000):
            rows.append([w, fmt_time(self.t(f"scale/refit_exact/{w}")), fmt_time(self.t(f"scale/refit_stats/{w}")),
                         f"{100 * (self.counter(f'scale/refit_stats/{w}', 'gram_fraction') or 0):.0f}%",
                         f"{self.counter(f'scale/refit_stats/{w}', 'rebuilds/iter') or 0:.3f}"])
        parts.append("Window (pendulum data, σ = 0.01, degree 2: 15 features; a refit after 25 new transitions):\n\n" +
                     table(["window", "exact refit (re-reads the window)", "statistics: 25 rows in and out + solve",
                            "refits the rule sent to the Gram path", "rebuilds per refit"], rows))
        rows = [[b, fmt_time(self.t(f"ingest/stats/batch{b}")),
                 f"{self.counter(f'ingest/stats/batch{b}', 'transitions/s') or 0:.3g}"] for b in (1, 25, 1000)]
        parts.append("Keeping the statistics while ingesting (window 400, in process):\n\n" +
                     table(["batch", "time per batch", "transitions/s"], rows))
        return "\n\n".join(parts)

    def policy_tables(self):
        """Acting with a dyna policy and training one, against the PyTorch peer."""
        if not self.policy:
            return "(the policy benchmarks were not run)"
        p = self.policy
        sec = lambda name: p.get(name, {}).get("seconds")  # noqa: E731
        torch_act = self.torch.get("act", {}).get("seconds")
        rows = []
        for label, name, peer in (
                ("[64, 64] tanh, `Policy::ActInto` (caller's scratch)", "policy/act/64x64/into", True),
                ("[64, 64] tanh, `Policy::Act(VectorXd)` (what act serves)", "policy/act/64x64/vector", True),
                ("[64, 64] tanh, batched `Act` on one row, warm workspace", "policy/act/64x64/one_row_batch", False),
                ("[64, 64] tanh, before: a workspace and matrices per call", "policy/act/64x64/fresh_batch", False),
                (f"sparse policy, {int(p.get('sparse/act/pendulum', {}).get('terms', 0))} terms of the degree-3 "
                 f"library, `SparsePolicy::Act(VectorXd)`", "sparse/act/pendulum", False)):
            t = sec(name)
            rows.append([label, fmt_time(t), fmt_time(torch_act) if peer else "–",
                         fmt_ratio(ratio(torch_act, t)) if peer else "–"])
        act = sec("policy/act/64x64/vector")
        self.targets.append(("act: policy, [64, 64] tanh network, one state in process", fmt_time(act),
                             f"PyTorch {fmt_time(torch_act)}", fmt_ratio(ratio(torch_act, act)), "≤ 2 µs",
                             act is not None and act <= 2e-6))
        sparse = sec("sparse/act/pendulum")
        self.targets.append(("act: sparse policy, one state in process", fmt_time(sparse), "–", "–",
                             "≤ 0.2 µs", sparse is not None and sparse <= 0.2e-6))
        header = ["one action, one state (pendulum observation)", "ours", "PyTorch, batch 1",
                  "PyTorch / ours"]
        parts = [table(header, rows)]

        def to_target(reached, cpu, steps):
            if reached is None:
                return "–"
            return f"{cpu:.1f} s ({steps / 1e6:.2f} M steps)" if reached else \
                f"not reached in {steps / 1e6:.2f} M steps ({cpu:.0f} s)"

        rows = []
        torch_ppo = self.torch.get("ppo", {})
        ours_ppo = p.get("trainer/ppo/to_target", {})
        for label, steps_name, run in (("PPO (ours)", "trainer/ppo/steps", ours_ppo),
                                       ("gradient through the model (ours)", "trainer/gradient/steps",
                                        p.get("trainer/gradient/to_target", {}))):
            reached = None if not run else bool(run.get("reached"))
            rows.append([label, f"{p.get(steps_name, {}).get('steps/s', 0):,.0f}",
                         to_target(reached, run.get("cpu_seconds", 0), run.get("steps", 0)),
                         f"{run.get('return', float('nan')):.1f}", f"{run.get('best_return', float('nan')):.1f}",
                         f"{run.get('budget', 0) / 1e6:.2f} M"])
        if torch_ppo:
            rows.append(["PPO (PyTorch peer)", f"{torch_ppo['steps_per_second']:,.0f}",
                         to_target(torch_ppo["reached"], torch_ppo["cpu_seconds"], torch_ppo["steps"]),
                         f"{torch_ppo['return']:.1f}", f"{torch_ppo['best_return']:.1f}",
                         f"{torch_ppo['budget'] / 1e6:.2f} M"])
        target = ours_ppo.get("target", torch_ppo.get("target"))
        header = ["trainer", "surrogate steps/s", f"CPU time to a mean-action return ≥ {target:.1f}",
                  "last return", "best return", "budget"]
        parts.append(table(header, rows))
        return "\n\n".join(parts)

    def policy_http_table(self):
        """A dyna session acting by its policy over HTTP (sindyrl_bench_http's policy scenarios)."""
        h = self.http
        one = h.get("policy_act_1client")
        if not one and "policy_act_8clients_shared" not in h:
            return "(the HTTP policy scenarios were not run)"
        us = lambda ms: fmt_time(ms * 1e-3)  # noqa: E731 — the in-process act is µs
        parts = []
        if one:
            parts.append("One client:\n\n" + table(
                ["HTTP p50", "HTTP p99", "in-process p50 (`Session::Act`)", "in-process p99",
                 "p50 overhead", "GET /healthz p50"],
                [[us(one["http"]["p50_ms"]), us(one["http"]["p99_ms"]), us(one["in_process"]["p50_ms"]),
                  us(one["in_process"]["p99_ms"]), us(one["overhead_p50_ms"]), us(one["healthz"]["p50_ms"])]]))
        rows = []
        for key, label in (("policy_act_8clients_shared", "one shared session"),
                           ("policy_act_8clients_own", "a session each")):
            r = h.get(key)
            if not r:
                continue
            lat = r["latency"]
            client, daemon = r.get("client_cpu_us_per_act"), r.get("daemon_cpu_us_per_act")
            # What the 2 cores could serve if the run had them to itself: cores / CPU per act.
            cores = self.cpu["cores"] or 2
            bound = f"{cores / (client + daemon) * 1e6:,.0f}" if client and daemon else "–"
            cpu = f"{client:.1f} / {daemon:.1f} µs" if client and daemon else "–"
            rows.append([label, f"{r['acts_per_second']:,.0f}", us(lat["p50_ms"]), us(lat["p99_ms"]),
                         us(lat["max_ms"]), lat["count"], cpu, bound,
                         f"{r.get('load_average_1min', float('nan')):.1f}"])
            if key == "policy_act_8clients_shared":
                self.targets.append(("act: policy over HTTP, 8 clients on one dyna session, on 2 cores",
                                     f"{r['acts_per_second']:.0f} act/s, p99 {lat['p99_ms']:.2f} ms "
                                     f"(cores ÷ CPU per act: {bound})",
                                     "–", "–", "≥ 40,000 act/s", r["acts_per_second"] >= 40000))
        if rows:
            parts.append("Eight concurrent clients, one connection each, acting as fast as they can (3 s):\n\n" +
                         table(["8 clients on", "act/s", "p50", "p99", "max", "requests",
                                "CPU per act, client / daemon", "cores ÷ CPU per act", "load average"], rows))
        return "\n\n".join(parts)

    def target_table(self):
        rows = [[w, o, ref, r, t, "met" if ok else "**missed**"] for w, o, ref, r, t, ok in self.targets]
        return table(["target", "ours", "reference", "ratio", "wanted", ""], rows)

    def lead_figures(self):
        fit = self.t("fit/exact/2000x15")
        gram = self.t("fit/gram_from_data/2000x15")
        act = self.http.get("act_1client_1000x30", {})
        return (f"fit of 2,000 transitions × 15 features: {fmt_time(fit)} exact, {fmt_time(gram)} through the "
                f"statistics; act at 1,000 × 30: {fmt_time(self.t('plan/rs/pendulum/1000x30'))} in process (planner), "
                f"{fmt_ms(act.get('http', {}).get('p50_ms'))} p50 over HTTP.")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", required=True)
    parser.add_argument("--template", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--commit", default="unknown")
    parser.add_argument("--flags", default="")
    args = parser.parse_args()
    r = Report(args.results, args.commit, args.flags)
    sections = {
        "MACHINE": r.machine(),
        "FIT_TABLE": r.fit_table(),
        "MECHANICAL_FIT_TABLE": r.mechanical_fit_table(),
        "PLAN_TABLE": r.plan_table(),
        "ISA_TABLE": r.isa_table(),
        "PLAN_CHECK": r.plan_check(),
        "NN_PLAN_TABLE": r.nn_plan_table(),
        "NN_KERNEL_LINE": r.nn_kernel_line(),
        "TWO_THREAD_TABLE": r.two_thread_table(),
        "LIBM_LINE": r.libm_line(),
        "MODEL_TABLE": r.model_table(),
        "HTTP_TABLES": r.http_tables(),
        "NN_ACT_TABLE": r.nn_act_table(),
        "SCALING_TABLES": r.scaling_tables(),
        "POLICY_TABLES": r.policy_tables(),
        "POLICY_HTTP_TABLE": r.policy_http_table(),
        "LEAD_FIGURES": r.lead_figures(),
    }
    sections["TARGET_TABLE"] = r.target_table()  # after the others: they collect the targets
    with open(args.template) as f:
        text = f.read()
    missing = set(re.findall(r"\{\{([A-Z_]+)\}\}", text)) - set(sections)
    if missing:
        sys.exit(f"report.py: unknown placeholders {sorted(missing)}")
    for key, value in sections.items():
        text = text.replace("{{" + key + "}}", value)
    with open(args.out, "w") as f:
        f.write(text)
    print(sections["TARGET_TABLE"])
    print()
    print(sections["FIT_TABLE"])
    print()
    print(sections["PLAN_TABLE"])
    print()
    print(sections["ISA_TABLE"])
    print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
