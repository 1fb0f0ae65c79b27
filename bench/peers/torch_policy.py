#!/usr/bin/python3
"""PyTorch peer of sindyrl's dyna policies, run on what `sindyrl_bench_policy --export DIR` wrote.

  /usr/bin/python3 torch_policy.py DIR [--out torch.json] [--min-time 1.0] [--ppo-budget STEPS]

- Act: one forward pass of a [64, 64] tanh MLP (3 → 1) at batch 1 under torch.no_grad(), the
  mean scaled to the bounds and clamped, as sindyrl's Policy::Act; median CPU time per call.
- PPO with sindyrl's PpoTrainer settings (sindy-rl's: lr 3e-4, γ 0.99, λ 0.95, clip 0.2,
  batch 4000 of 200-step rollouts, minibatch 128, 30 epochs, value clip 0.2, gradient norm
  clip 0.5, value coefficient 0.5, [64, 64] tanh, state-independent log-std) and its details:
  Xavier-uniform weights, the policy's output layer × 0.01, a running observation filter and
  reward scaling by the running std of the return, advantages normalized per minibatch. On
  the same Pendulum-v1 map as the benchmark's surrogate, trained from scratch until the mean
  action's return on the exported 20 starts reaches the exported target or the budget is
  spent. Reports steps/s and the training's CPU seconds (evaluations not counted).

One thread (torch.set_num_threads(1)), float32 networks (PyTorch's default), float64 dynamics.
"""

import argparse
import json
import math
import os
import sys
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from torch import nn  # noqa: E402

torch.set_num_threads(1)

# ---- Pendulum-v1 ----------------------------------------------------------------------------

A, B, DT, MAX_SPEED, MAX_TORQUE = 15.0, 3.0, 0.05, 8.0, 2.0


def step(x, u):
    """Pendulum-v1 on (cos θ, sin θ, θ̇): the speed, clipped, then the angle by the new speed (a
    rotation), projected back on the unit circle, as bench_policy.cpp's GymPendulumMap."""
    c, s = x[:, 0], x[:, 1]
    w = np.clip(x[:, 2] + (A * s + B * np.clip(u, -MAX_TORQUE, MAX_TORQUE)) * DT, -MAX_SPEED, MAX_SPEED)
    rc, rs = np.cos(w * DT), np.sin(w * DT)
    c1, s1 = c * rc - s * rs, s * rc + c * rs
    r = np.hypot(c1, s1)
    return np.stack([c1 / r, s1 / r, w], axis=1)


def cost(x, u):
    """Gymnasium's −reward: θ² (θ in [−π, π]) + 0.1 θ̇² + 0.001 u²."""
    th = np.arctan2(x[:, 1], x[:, 0])
    return th * th + 0.1 * x[:, 2] ** 2 + 0.001 * u * u


# ---- the policy -----------------------------------------------------------------------------


def mlp(sizes, output_scale=1.0):
    layers = []
    for i in range(len(sizes) - 1):
        lin = nn.Linear(sizes[i], sizes[i + 1])
        nn.init.xavier_uniform_(lin.weight)
        nn.init.zeros_(lin.bias)
        layers.append(lin)
        if i + 2 < len(sizes):
            layers.append(nn.Tanh())
    with torch.no_grad():
        layers[-1].weight.mul_(output_scale)
    return nn.Sequential(*layers)


class RunningMoments:
    """Chan et al.'s merge of batch moments (sindyrl's RunningMoments)."""

    def __init__(self):
        self.count, self.mean, self.var = 0.0, None, None

    def update(self, rows):
        n = rows.shape[0]
        m, v = rows.mean(axis=0), rows.var(axis=0)
        if self.count == 0:
            self.count, self.mean, self.var = float(n), m, v
            return
        total = self.count + n
        delta = m - self.mean
        self.mean = self.mean + delta * (n / total)
        self.var = (self.var * self.count + v * n + delta ** 2 * (self.count * n / total)) / total
        self.count = total


class Ppo:
    def __init__(self, o, hidden, output_scale, seed=1):
        torch.manual_seed(seed)
        self.o = o
        self.rng = np.random.default_rng(seed)
        self.centre, self.half = 0.0, MAX_TORQUE
        self.pi = mlp([3, *hidden, 1], output_scale)
        self.log_std = nn.Parameter(torch.zeros(1))
        self.v = mlp([3, *o["value_hidden"], 1])
        self.params = [*self.pi.parameters(), self.log_std, *self.v.parameters()]
        self.opt = torch.optim.Adam(self.params, lr=o["learning_rate"])
        self.obs_mean, self.obs_std = np.zeros(3), np.ones(3)
        self.obs_stats, self.ret_stats = RunningMoments(), RunningMoments()
        self.length = 200
        self.rows = (o["batch"] + self.length - 1) // self.length

    def z(self, x):
        return torch.as_tensor((x - self.obs_mean) / self.obs_std, dtype=torch.float32)

    def mean(self, z):
        return self.centre + self.half * self.pi(z)

    def act(self, x):
        with torch.no_grad():
            m = self.mean(self.z(x)).numpy()[:, 0].astype(np.float64)
        return np.clip(m, -MAX_TORQUE, MAX_TORQUE)

    def collect(self, starts):
        n, t = self.rows, self.length
        x = starts[self.rng.integers(0, len(starts), n)]
        xs, acts, rewards = np.empty((t, n, 3)), np.empty((t, n)), np.empty((t, n))
        sigma = self.half * math.exp(float(self.log_std))
        for k in range(t):
            with torch.no_grad():
                m = self.mean(self.z(x)).numpy()[:, 0].astype(np.float64)
            a = m + sigma * self.rng.standard_normal(n)
            u = np.clip(a, -MAX_TORQUE, MAX_TORQUE)
            xs[k], acts[k], rewards[k] = x, a, -cost(x, u)
            x = step(x, u)
        return xs, acts, rewards, x

    def logp(self, z, a):
        sigma = self.half * torch.exp(self.log_std)
        d = (a - self.mean(z)[:, 0]) / sigma
        return -0.5 * d * d - torch.log(sigma) - 0.5 * math.log(2 * math.pi)

    def iteration(self, starts):
        o, n, t = self.o, self.rows, self.length
        xs, acts, rewards, x_last = self.collect(starts)
        flat = xs.reshape(-1, 3)
        if o["normalize_observations"]:
            self.obs_stats.update(flat)
            self.obs_mean, self.obs_std = self.obs_stats.mean, np.sqrt(self.obs_stats.var + 1e-8)
        z_all = self.z(flat)
        a_all = torch.as_tensor(acts.reshape(-1), dtype=torch.float32)
        with torch.no_grad():
            logp_old = self.logp(z_all, a_all)
            v_old = self.v(z_all)[:, 0]
            boot = self.v(self.z(x_last))[:, 0].numpy().astype(np.float64)
        r = rewards
        if o["scale_rewards"]:
            acc, ret = np.zeros(n), np.empty((t, n))
            for k in range(t):
                acc = o["gamma"] * acc + rewards[k]
                ret[k] = acc
            self.ret_stats.update(ret.reshape(-1, 1))
            r = np.clip(rewards / math.sqrt(self.ret_stats.var[0] + 1e-8), -10.0, 10.0)
        values = v_old.numpy().astype(np.float64).reshape(t, n)
        adv = np.empty((t, n))
        next_v, next_a = boot, np.zeros(n)
        for k in range(t - 1, -1, -1):  # GAE; the rollout's end is bootstrapped, never terminal
            delta = r[k] + o["gamma"] * next_v - values[k]
            adv[k] = delta + o["gamma"] * o["lambda"] * next_a
            next_v, next_a = values[k], adv[k]
        adv_all = torch.as_tensor(adv.reshape(-1), dtype=torch.float32)
        target_all = adv_all + v_old
        total = flat.shape[0]
        for _ in range(o["epochs"]):
            order = torch.as_tensor(self.rng.permutation(total))
            for s in range(0, total, o["minibatch"]):
                i = order[s:s + o["minibatch"]]
                adv_mb = adv_all[i]
                if len(i) > 1:
                    adv_mb = (adv_mb - adv_mb.mean()) / (adv_mb.std(unbiased=False) + 1e-8)
                z = z_all[i]
                log_ratio = self.logp(z, a_all[i]) - logp_old[i]
                ratio = torch.exp(torch.clamp(log_ratio, max=20.0))
                pl = -torch.min(ratio * adv_mb, torch.clamp(ratio, 1 - o["clip"], 1 + o["clip"]) * adv_mb).mean()
                v = self.v(z)[:, 0]
                vt, vo = target_all[i], v_old[i]
                vc = vo + torch.clamp(v - vo, -o["value_clip"], o["value_clip"])
                vl = 0.5 * torch.max((v - vt) ** 2, (vc - vt) ** 2).mean()
                loss = pl + o["value_coef"] * vl
                self.opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(self.params, o["grad_clip"])
                self.opt.step()
        return n * t


def evaluate(agent, starts, length):
    x, total = starts.copy(), np.zeros(len(starts))
    for _ in range(length):
        u = agent.act(x)
        total -= cost(x, u)
        x = step(x, u)
    return float(total.mean())


# ---- timing ---------------------------------------------------------------------------------


def time_act(min_time):
    """Median CPU time per action of batch-1 forward passes (blocks of 1,000 calls)."""
    torch.manual_seed(1)
    net = mlp([3, 64, 64, 1])
    xs = [torch.as_tensor(np.random.default_rng(7).uniform(-1, 1, (1, 3)), dtype=torch.float32)
          for _ in range(16)]
    per_call, start = [], time.perf_counter()
    with torch.no_grad():
        while len(per_call) < 3 or time.perf_counter() - start < min_time:
            t0 = time.process_time()
            for j in range(1000):
                torch.clamp(MAX_TORQUE * net(xs[j % 16]), -MAX_TORQUE, MAX_TORQUE)
            per_call.append((time.process_time() - t0) / 1000)
    return float(np.median(per_call)), len(per_call) * 1000


def load(path):
    with open(path + ".shape") as f:
        rows, cols = (int(v) for v in f.read().split())
    return np.fromfile(path, dtype="<f8").reshape(rows, cols)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir")
    parser.add_argument("--out", default=None)
    parser.add_argument("--min-time", type=float, default=1.0)
    parser.add_argument("--ppo-budget", type=int, default=None, help="default: the manifest's")
    args = parser.parse_args()
    with open(os.path.join(args.dir, "policy_manifest.json")) as f:
        m = json.load(f)
    out = {"torch": torch.__version__, "python": sys.version.split()[0],
           "threads": torch.get_num_threads()}

    seconds, calls = time_act(args.min_time)
    out["act"] = {"seconds": seconds, "calls": calls}
    print(f"peer act [64, 64] batch 1: {seconds * 1e6:.2f} µs per call ({calls} calls)")

    budget = args.ppo_budget or m["ppo_budget"]
    evals, train = load(m["eval_starts"]), load(m["train_starts"])
    agent = Ppo(m["ppo"], m["hidden"], m["output_scale"])
    cpu, steps, ret, best, reached = 0.0, 0, -math.inf, -math.inf, False
    while steps < budget and not reached:
        t0 = time.process_time()
        steps += agent.iteration(train)
        cpu += time.process_time() - t0
        ret = evaluate(agent, evals, m["episode"])
        best = max(best, ret)
        reached = ret >= m["target"]
        if (steps // 4000) % 25 == 0:
            print(f"  ppo {steps} steps, {cpu:.1f} s CPU: return {ret:.1f}", flush=True)
    out["ppo"] = {"cpu_seconds": cpu, "steps": steps, "steps_per_second": steps / cpu,
                  "reached": reached, "return": ret, "best_return": best,
                  "target": m["target"], "budget": budget}
    print(f"peer ppo: {steps / cpu:.0f} steps/s; "
          + (f"reached {ret:.1f} in {cpu:.1f} s CPU, {steps} steps" if reached
             else f"not reached in {steps} steps ({cpu:.1f} s CPU), best {best:.1f}"))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
