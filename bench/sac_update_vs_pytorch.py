#!/usr/bin/env python3
"""One flat SAC update at Maze2D's paper sizes ([256]x4 policy and twin Q, batch 1024) in PyTorch CPU
beside sisl's burn update (`cargo bench --bench sac_update`), at 1 and 2 threads, as
ratios; plus the achieved FLOP rate of each as a fraction of this CPU's measured sgemm peak.

    python3 -m venv .venv-torch && .venv-torch/bin/pip install numpy torch   # ~5 GB: the PyPI wheel pulls CUDA
    .venv-torch/bin/python bench/sac_update_vs_pytorch.py [--quick]

The PyTorch update is the same computation as sisl_learner::imp_sac::ImpSac::update without RND and
behaviour cloning: target from the policy's next action and the target twin Q, critic MSE step,
Polyak averaging, policy step on alpha*log pi - min Q, then alpha's step toward the target entropy.
Both leave the critic's weight gradients out of the policy step (sisl through a copy of the critic
without autodiff, PyTorch by freezing the critic's parameters for that step, as Spinning Up's SAC
does): only the action's gradient through Q is needed.
"""
import argparse
import time

import torch
from torch import nn

import criterion_bench
import torch_nets

S, T, A, HIDDEN, B = 4, 1, 2, [256] * 4, 1024
GAMMA, TAU, LR = 0.99, 0.005, 3e-4
LOG_STD_MIN, LOG_STD_MAX, EDGE = -20.0, 2.0, 1e-6


def mlp(i, o):
    return torch_nets.mlp(i, HIDDEN, o)


def linear_flops(i, o):
    """Multiply-adds of one forward pass of mlp(i, o) over the batch, as FLOPs."""
    dims = [i] + HIDDEN + [o]
    return 2 * B * sum(a * b for a, b in zip(dims, dims[1:]))


def update_flops():
    """An estimate of one update's FLOPs: forward passes, plus 2x forward for each backward pass.

    target: policy + 2 target Q forward; critic: 2 Q forward + backward; policy step: policy + 2 Q
    forward, backward through the policy (input and weight gradients) and through the Qs (input
    gradients only: 1x forward)."""
    pol, q = linear_flops(S + T, 2 * A), linear_flops(S + T + A, 1)
    return (pol + 2 * q) + 3 * (2 * q) + 3 * pol + 2 * (2 * q)


class Sac:
    def __init__(self):
        self.policy = mlp(S + T, 2 * A)
        self.critic = nn.ModuleList([mlp(S + T + A, 1), mlp(S + T + A, 1)])
        self.target = nn.ModuleList([mlp(S + T + A, 1), mlp(S + T + A, 1)])
        self.target.load_state_dict(self.critic.state_dict())
        for p in self.target.parameters():
            p.requires_grad_(False)
        self.log_alpha = torch.tensor(0.1).log().requires_grad_()
        self.opt_pi = torch.optim.Adam(self.policy.parameters(), lr=LR)
        self.opt_q = torch.optim.Adam(self.critic.parameters(), lr=LR)
        self.opt_alpha = torch.optim.Adam([self.log_alpha], lr=3e-4)

    def sample(self, x):
        mean, log_std = self.policy(x).chunk(2, -1)
        log_std = log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)
        u = mean + log_std.exp() * torch.randn_like(mean)
        gauss = (-0.5 * ((u - mean) / log_std.exp()).pow(2) - log_std - 0.9189385332046727).sum(-1, keepdim=True)
        squash = torch.log(1 + EDGE - torch.tanh(u).pow(2)).sum(-1, keepdim=True)
        return torch.tanh(u), gauss - squash

    def update(self, x, a, r, done, x2):
        alpha = self.log_alpha.exp().item()
        with torch.no_grad():
            a2, logp2 = self.sample(x2)
            xa2 = torch.cat([x2, a2], -1)
            v = torch.min(self.target[0](xa2), self.target[1](xa2)) - alpha * logp2
            y = r + (1 - done) * GAMMA * v
        xa = torch.cat([x, a], -1)
        loss_q = 0.5 * ((self.critic[0](xa) - y).pow(2).mean() + (self.critic[1](xa) - y).pow(2).mean())
        self.opt_q.zero_grad(set_to_none=True)
        loss_q.backward()
        self.opt_q.step()
        with torch.no_grad():
            for p, tp in zip(self.critic.parameters(), self.target.parameters()):
                tp.mul_(1 - TAU).add_(TAU * p)
        for p in self.critic.parameters():
            p.requires_grad_(False)
        a_new, logp = self.sample(x)
        xa_new = torch.cat([x, a_new], -1)
        loss_pi = (alpha * logp - torch.min(self.critic[0](xa_new), self.critic[1](xa_new))).mean()
        self.opt_pi.zero_grad(set_to_none=True)
        loss_pi.backward()
        self.opt_pi.step()
        for p in self.critic.parameters():
            p.requires_grad_(True)
        loss_alpha = -(self.log_alpha * (logp.detach().mean() - A)).mean()
        self.opt_alpha.zero_grad(set_to_none=True)
        loss_alpha.backward()
        self.opt_alpha.step()


def torch_rate(threads, steps):
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    sac = Sac()
    rows = torch.rand(B, 2 * S + A + 2) * 2 - 1
    s, a, r, d, s2 = rows[:, :S], rows[:, S:S + A], rows[:, S + A:S + A + 1], rows[:, S + A + 1:S + A + 2], rows[:, S + A + 2:]
    one = torch.ones(B, T)
    x, x2 = torch.cat([s, one], -1), torch.cat([s2, one], -1)
    for _ in range(10):
        sac.update(x, a, r, d, x2)
    t = time.perf_counter()
    for _ in range(steps):
        sac.update(x, a, r, d, x2)
    return steps / (time.perf_counter() - t)


def matmul_gflops(threads, x, w, warmup, reps):
    """GFLOP/s of `x @ w` in PyTorch on `threads` threads."""
    torch.set_num_threads(threads)
    for _ in range(warmup):
        x @ w
    t = time.perf_counter()
    for _ in range(reps):
        x @ w
    return 2 * x.shape[0] * x.shape[1] * w.shape[1] * reps / (time.perf_counter() - t) / 1e9


def sgemm_peak(threads):
    """GFLOP/s of a large float32 matmul in PyTorch (MKL/oneDNN): this CPU's practical peak."""
    n = 2048
    return matmul_gflops(threads, torch.rand(n, n), torch.rand(n, n), 3, 20)


LAYER_FLOPS = 2 * B * 256 * 256


def torch_layer(threads):
    """GFLOP/s of the update's typical layer product, [1024, 256] x [256, 256]."""
    return matmul_gflops(threads, torch.rand(B, 256), torch.rand(256, 256), 20, 500)


def burn_rates(threads, quick):
    """Updates/s with one gradient shard per thread (sisl's setting) and with the whole batch at once,
    and the layer product's GFLOP/s, of the criterion benchmark."""
    criterion_bench.run("sac_update", 5 if quick else 15, threads)
    ns = lambda name: criterion_bench.mean_ns("sac_update", name)
    return 1e9 / ns("maze2d_paper_sizes"), 1e9 / ns("maze2d_paper_sizes_unsharded"), LAYER_FLOPS / ns("layer_matmul_1024x256x256")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    steps = 30 if args.quick else 150
    flops = update_flops()
    print(f"PyTorch {torch.__version__} ({torch.backends.cpu.get_cpu_capability()}), batch {B}, [256]x4, "
          f"~{flops / 1e9:.2f} GFLOP per update (estimate)")
    for threads in (1, 2):
        t = torch_rate(threads, steps)
        b, whole, b_layer = burn_rates(threads, args.quick)
        peak = sgemm_peak(threads)
        t_layer = torch_layer(threads)
        print(f"  {threads} thread(s): burn {b:6.1f} updates/s ({b * flops / 1e9:5.1f} GFLOP/s, {b * flops / 1e9 / peak:5.1%} of peak)"
              f"   PyTorch {t:6.1f} updates/s ({t * flops / 1e9:5.1f} GFLOP/s)   sgemm peak {peak:6.1f} GFLOP/s"
              f"   ratio burn/PyTorch {b / t:.2f}x")
        print(f"      burn without gradient shards: {whole:6.1f} updates/s, ratio {whole / t:.2f}x")
        print(f"      layer product [1024,256]x[256,256]: burn {b_layer:6.1f} GFLOP/s   PyTorch {t_layer:6.1f} GFLOP/s   ratio {b_layer / t_layer:.2f}x")


if __name__ == "__main__":
    main()
