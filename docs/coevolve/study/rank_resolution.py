"""If a selector's favourite were the truly best team, how would the Figure 2 analysis rank it?

    python3 docs/coevolve/study/rank_resolution.py docs/coevolve/study/team-ppw3-s1/results.json

A normal model built from the analysis itself (a results.json of `--trials 2` or more, which
measures the ratings' split-half reliability R): each team's true Elo is drawn from its posterior
given its rating (shrunk by R toward the mean), then measured again with the noise variance
(1 - R) of the ratings' spread; the truly best team's rank among the re-measured ratings is
counted, 2,000 times. With R of the full estimate (all the analysis' games per pairing) and of
one half (half of them). The
noise is taken as the same for every team, an approximation: extreme teams' ratings are
noisier."""
import json, sys, random, statistics as st
a = json.load(open(sys.argv[1]))
r = [t["elo"] for t in a["teams"]]
m, var = st.fmean(r), st.pvariance(r)
rel = a["reliability"]
half = rel["trials_per_half"]
games = lambda n: f"{n} game{'s' if n > 1 else ''}"
for label, R in ((f"{games(a['config']['trials'])} (full)", rel["full"]), (f"{games(half)} (a half)", rel["split_half"])):
    rng = random.Random(0)
    ranks = []
    for _ in range(2000):
        t = [m + R * (x - m) + rng.gauss(0, (R * (1 - R) * var) ** 0.5) for x in r]
        o = [x + rng.gauss(0, ((1 - R) * var) ** 0.5) for x in t]
        best = max(range(len(t)), key=t.__getitem__)
        ranks.append(1 + sum(1 for x in o if x > o[best]))
    ranks.sort()
    p5 = sum(1 for k in ranks if k <= 5) / len(ranks)
    print(f"{label}: R {R:.3f}, P(rank <= 5) {p5:.3f}, median rank {ranks[len(ranks)//2]}, 90th pct {ranks[int(.9*len(ranks))]}")
