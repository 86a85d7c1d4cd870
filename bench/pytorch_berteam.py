"""A batched PyTorch version of BERTeam's no-observation update, for comparison with
`berteam bench berteam` (see BENCHMARKS.md).

Same architecture as the Rust crate (and the research's experiments): vocabulary of N agents
plus [CLS2] and [MASK]; encoder over the [CLS2] token; decoder over the team with the
"PositionalAppender" (sinusoid appended, Linear 2d -> d, dropout); post-norm, ReLU, d_model 128,
4 heads, 3 + 3 layers, feed-forward 512, dropout 0.1; output Linear(d -> N). One update: 1024
samples in minibatches of 256 (4 Adam steps, lr 1e-3), BERT-style masking, weighted
cross-entropy on the masked positions divided by the minibatch size.

Usage: python bench/pytorch_berteam.py [--threads 2] [--reps 5] [--agents 7]
"""

import argparse
import json
import math
import time

import torch
from torch import nn


class PositionalAppender(nn.Module):
    def __init__(self, d, dropout):
        super().__init__()
        self.proj = nn.Linear(2 * d, d)
        self.drop = nn.Dropout(dropout)
        self.d = d

    def forward(self, x):
        b, t, d = x.shape
        pos = torch.arange(t, dtype=torch.float32).unsqueeze(1)
        div = torch.exp(torch.arange(0, d, 2, dtype=torch.float32) * (-math.log(10000.0) / d))
        pe = torch.zeros(t, d)
        pe[:, 0::2] = torch.sin(pos * div)
        pe[:, 1::2] = torch.cos(pos * div)
        return self.drop(self.proj(torch.cat([x, pe.expand(b, t, d)], dim=2)))


class Berteam(nn.Module):
    def __init__(self, n, d=128, heads=4, layers=3, ff=512, dropout=0.1):
        super().__init__()
        self.n = n
        self.embed = nn.Embedding(n + 2, d)
        self.pos = PositionalAppender(d, dropout)
        self.transformer = nn.Transformer(
            d_model=d, nhead=heads, num_encoder_layers=layers, num_decoder_layers=layers,
            dim_feedforward=ff, dropout=dropout, activation="relu", batch_first=True,
            norm_first=False,
        )
        self.out = nn.Linear(d, n)

    def forward(self, teams):
        b = teams.shape[0]
        cls2 = torch.full((b, 1), self.n, dtype=torch.long)
        memory_in = self.embed(cls2)
        tgt = self.pos(self.embed(teams))
        return self.out(self.transformer(memory_in, tgt))


def mask_batch(teams, n, gen):
    b, k = teams.shape
    rate = torch.randint(0, k + 1, (b, 1), generator=gen).float() / k
    masked = torch.rand(b, k, generator=gen) < rate
    masked[torch.arange(b), torch.randint(0, k, (b,), generator=gen)] = True
    r = torch.rand(b, k, generator=gen)
    inputs = teams.clone()
    inputs[masked & (r < 0.8)] = n + 1
    rand = masked & (r >= 0.8) & (r < 0.9)
    inputs[rand] = torch.randint(0, n, (int(rand.sum()),), generator=gen)
    return inputs, masked.float()


def update(model, optim, n, gen, batch=1024, minibatch=256, k=2):
    for _ in range(batch // minibatch):
        teams = torch.randint(0, n, (minibatch, k), generator=gen)
        weights = torch.rand(minibatch, generator=gen) * 1.5 + 0.5
        inputs, masked = mask_batch(teams, n, gen)
        logp = torch.log_softmax(model(inputs), dim=2)
        nll = -logp.gather(2, teams.unsqueeze(2)).squeeze(2)
        per_item = (nll * masked).sum(1) / masked.sum(1)
        loss = (per_item * weights).sum() / minibatch
        optim.zero_grad()
        loss.backward()
        optim.step()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--agents", type=int, default=7)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(1)
    model = Berteam(args.agents)
    model.train()
    optim = torch.optim.Adam(model.parameters(), lr=1e-3)
    update(model, optim, args.agents, gen)  # warm-up
    times = []
    for _ in range(args.reps):
        t = time.perf_counter()
        update(model, optim, args.agents, gen)
        times.append((time.perf_counter() - t) * 1e3)
    times.sort()
    print(json.dumps({
        "torch": torch.__version__, "threads": args.threads, "agents": args.agents,
        "update_1024_ms": times[len(times) // 2], "min_ms": times[0], "max_ms": times[-1],
    }))


if __name__ == "__main__":
    main()
