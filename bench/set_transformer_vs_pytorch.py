#!/usr/bin/env python3
"""The Set Transformer task encoder on one 8192-transition context in PyTorch CPU beside sisl's burn encoder
(`cargo bench --bench task_encoder`): encoding alone (no autodiff) and encoding with its backward pass, at 1
and 2 threads, as ratios.

    python3 -m venv .venv-torch && .venv-torch/bin/pip install numpy torch   # ~5 GB: the PyPI wheel pulls CUDA
    .venv-torch/bin/python bench/set_transformer_vs_pytorch.py [--quick]
"""
import argparse
import math
import time

import torch
import torch.nn.functional as F
from torch import nn

import criterion_bench
from torch_nets import mlp

CONTEXT, WIDTH, E_DIM, HIDDEN, POINTS, HEADS = 8192, 20, 6, 128, 32, 4


class Mab(nn.Module):
    """sisl_nets' attention block: O = Q' + softmax(Q'K'^T / sqrt(dim)) V' over heads, then O + relu(fc_o(O))."""

    def __init__(self, dim_q, dim_k, dim):
        super().__init__()
        self.fc_q, self.fc_k, self.fc_v = nn.Linear(dim_q, dim), nn.Linear(dim_k, dim), nn.Linear(dim_k, dim)
        self.fc_o = nn.Linear(dim, dim)
        self.dim = dim

    def forward(self, q, k):
        q, v, k = self.fc_q(q), self.fc_v(k), self.fc_k(k)
        split = lambda x: torch.cat(x.split(self.dim // HEADS, 2), 0)
        qs, ks, vs = split(q), split(k), split(v)
        a = torch.softmax(qs.bmm(ks.transpose(1, 2)) / math.sqrt(self.dim), 2)
        o = torch.cat((qs + a.bmm(vs)).split(q.size(0), 0), 2)
        return o + F.relu(self.fc_o(o))


class Isab(nn.Module):
    def __init__(self, dim_in, dim):
        super().__init__()
        self.inducing = nn.Parameter(torch.empty(1, POINTS, dim).uniform_(-0.2, 0.2))
        self.mab0, self.mab1 = Mab(dim, dim_in, dim), Mab(dim_in, dim, dim)

    def forward(self, x):
        return self.mab1(x, self.mab0(self.inducing.repeat(x.size(0), 1, 1), x))


class Encoder(nn.Module):
    """ISAB -> ISAB -> PMA (one seed) -> MLP [128, 128] -> mean, std = 0.001 + softplus(softplus^-1(1) + out)."""

    def __init__(self):
        super().__init__()
        self.isab1, self.isab2 = Isab(WIDTH, HIDDEN), Isab(HIDDEN, HIDDEN)
        self.seed = nn.Parameter(torch.empty(1, 1, HIDDEN).uniform_(-0.2, 0.2))
        self.pma = Mab(HIDDEN, HIDDEN, HIDDEN)
        self.head = mlp(HIDDEN, [HIDDEN, HIDDEN], 2 * E_DIM)

    def forward(self, sets):
        x = self.isab2(self.isab1(sets))
        out = self.head(self.pma(self.seed.repeat(sets.size(0), 1, 1), x).reshape(sets.size(0), HIDDEN))
        mean, pre = out.chunk(2, -1)
        return mean, (F.softplus(pre + math.log(math.e - 1)) + 0.001).log()


def torch_rates(threads, steps):
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    enc = Encoder()
    x = torch.rand(1, CONTEXT, WIDTH) * 2 - 1

    def encode():
        with torch.no_grad():
            enc(x)

    def encode_backward():
        mean, log_std = enc(x)
        (mean.sum() + log_std.sum()).backward()

    rates = []
    for f in (encode, encode_backward):
        for _ in range(5):
            f()
        t = time.perf_counter()
        for _ in range(steps):
            f()
        rates.append(steps / (time.perf_counter() - t))
    return rates


def burn_rates(threads, quick):
    criterion_bench.run("task_encoder", 5 if quick else 15, threads)
    rate = lambda name: 1e9 / criterion_bench.mean_ns("task_encoder", name)
    return rate("encode_8192"), rate("encode_backward_8192")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    steps = 20 if args.quick else 100
    print(f"PyTorch {torch.__version__} ({torch.backends.cpu.get_cpu_capability()}), one context of {CONTEXT} x {WIDTH}, "
          f"hidden {HIDDEN}, {POINTS} inducing points, {HEADS} heads")
    for threads in (1, 2):
        t_enc, t_bwd = torch_rates(threads, steps)
        b_enc, b_bwd = burn_rates(threads, args.quick)
        print(f"  {threads} thread(s): encode burn {b_enc:6.1f}/s PyTorch {t_enc:6.1f}/s ratio {b_enc / t_enc:.2f}x"
              f"   encode+backward burn {b_bwd:6.1f}/s PyTorch {t_bwd:6.1f}/s ratio {b_bwd / t_bwd:.2f}x")


if __name__ == "__main__":
    main()
