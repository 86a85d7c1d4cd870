"""Table 2 on a Ray cluster: every algorithm of every seed trains in its own task, then one
evaluation task per seed plays the algorithm Elo on the trained runs.

Run (needs `pip install ./python[ray]`):

    python python/examples/table2_sweep.py --generations 30 --seeds 0 1 2 --cpus 2

`--address auto` joins a running cluster instead of starting a local one. Prints the wall time
and each seed's A[Elo] per algorithm with the mean and spread over seeds, and writes the seeds'
tables (what `results.json` of `berteam compare` holds for one seed) and their merge (what
`berteam compare --merge` writes) to `--out`. The evaluation here is shortened (`--games`
per pair and per fixed team, one game per fixed-team pairing, 50 bootstrap resamples); leave
`--games` at 50 for the research's.
"""

from __future__ import annotations

import argparse
import json
import time

import ray

from berteam.sweep import merge_tables, sweep


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=30)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--games", type=int, default=10, help="evaluation games per pair and per fixed team")
    parser.add_argument("--cpus", type=int, default=None, help="CPUs of a local cluster (default: all)")
    parser.add_argument("--address", default=None, help="a running cluster's address, e.g. auto")
    parser.add_argument("--out", default="table2-sweep.json")
    args = parser.parse_args()

    settings = {
        "generations": args.generations,
        "eval": {"games_per_pair": args.games, "games_per_fixed": args.games, "fixed_samples": 1, "bootstrap": 50},
    }
    if args.address:
        ray.init(address=args.address)
    else:
        ray.init(num_cpus=args.cpus, include_dashboard=False, log_to_driver=False)
    start = time.perf_counter()
    out = sweep("compare", [settings], seeds=args.seeds)
    wall = time.perf_counter() - start
    ray.shutdown()
    tables = [r["results"] for r in out]
    merged = merge_tables(tables)
    with open(args.out, "w") as f:
        json.dump({"settings": settings, "wall_s": wall, "seeds": [r["seed"] for r in out],
                   "tables": tables, "merged": merged}, f)
    print(f"{len(args.seeds)} seeds x 4 algorithms, {args.generations} generations: {wall:.0f} s")
    for r in out:
        cells = [f'{row["name"]}: {row["elo"][0]:.0f}' for row in r["results"]["rows"]]
        print(f'seed {r["seed"]}: ' + ", ".join(cells))
    cells = [f'{row["name"]}: {row["elo_mean"]:.0f} ± {row["elo_sd"]:.0f}' for row in merged["rows"]]
    print("every seed: " + ", ".join(cells))


if __name__ == "__main__":
    main()
