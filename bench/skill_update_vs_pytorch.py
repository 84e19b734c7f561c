#!/usr/bin/env python3
"""One SPiRL skill-model update (SPEC §1, paper sizes, batch 128) in PyTorch CPU beside sisl's burn
update (`cargo bench --bench skill_update`), at 1 and 2 threads, as ratios.

    python3 -m venv .venv-torch && .venv-torch/bin/pip install numpy torch   # ~5 GB: the PyPI wheel pulls CUDA
    .venv-torch/bin/python bench/skill_update_vs_pytorch.py [--quick]
"""
import argparse
import math
import time

import torch
from torch import nn

import criterion_bench
from torch_nets import mlp

S, A, Z, H, B = 4, 2, 10, 10, 128


class Skills(nn.Module):
    """The same network as sisl_nets::SkillModel: Linear -> LSTM(128) -> Linear; MLP [128]x6; MLP [128]x7."""

    def __init__(self):
        super().__init__()
        self.embed = nn.Linear(S + A, 128)
        self.lstm = nn.LSTM(128, 128, batch_first=True)
        self.head = nn.Linear(128, 2 * Z)
        self.decoder = mlp(S + Z, [128] * 6, A, leaky=True)
        self.prior = mlp(S, [128] * 7, 2 * Z, leaky=True)

    def loss(self, s, a, kl_weight=5e-4):
        out, _ = self.lstm(self.embed(torch.cat([s, a], -1)))
        q_mean, q_log_std = self.head(out[:, -1]).chunk(2, -1)
        q_log_std = q_log_std.clamp(-10, 2)
        z = q_mean + q_log_std.exp() * torch.randn_like(q_mean)
        mu = self.decoder(torch.cat([s, z[:, None].expand(-1, H, -1)], -1))
        recon = (0.5 * (a - mu).pow(2).sum((1, 2)) + 0.5 * H * A * math.log(2 * math.pi)).mean()
        kl_q = (0.5 * (q_mean.pow(2) + (2 * q_log_std).exp() - 1) - q_log_std).sum(-1).mean()
        p_mean, p_log_std = self.prior(s[:, 0]).chunk(2, -1)
        p_log_std = p_log_std.clamp(-10, 2)
        qm, ql = q_mean.detach(), q_log_std.detach()
        kl_p = (p_log_std - ql + ((2 * ql).exp() + (qm - p_mean).pow(2)) / (2 * (2 * p_log_std).exp()) - 0.5).sum(-1).mean()
        return recon + kl_weight * kl_q + kl_p


def torch_rate(threads, steps):
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    m = Skills()
    opt = torch.optim.Adam(m.parameters(), lr=1e-3)
    s, a = torch.rand(B, H, S) * 10, torch.rand(B, H, A) * 2 - 1
    for _ in range(10):
        opt.zero_grad(set_to_none=True)
        m.loss(s, a).backward()
        opt.step()
    t = time.perf_counter()
    for _ in range(steps):
        opt.zero_grad(set_to_none=True)
        m.loss(s, a).backward()
        opt.step()
    return steps / (time.perf_counter() - t)


def burn_rates(threads, quick):
    """Updates/s with one gradient shard per thread (sisl's setting) and with the whole batch at once."""
    criterion_bench.run("skill_update", 5 if quick else 15, threads, only="skill_update/paper_sizes")
    return [1e9 / criterion_bench.mean_ns("skill_update", name) for name in ("paper_sizes", "paper_sizes_unsharded")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    steps = 30 if args.quick else 150
    print(f"PyTorch {torch.__version__} (MKL {torch.backends.mkl.is_available()}, {torch.backends.cpu.get_cpu_capability()}), batch {B}, paper sizes")
    for threads in (1, 2):
        t = torch_rate(threads, steps)
        b, whole = burn_rates(threads, args.quick)
        print(f"  {threads} thread(s): burn {b:6.1f} updates/s   PyTorch {t:6.1f} updates/s   ratio burn/PyTorch {b / t:.2f}x"
              f"   (burn without gradient shards {whole:6.1f}/s, {whole / t:.2f}x)")


if __name__ == "__main__":
    main()
