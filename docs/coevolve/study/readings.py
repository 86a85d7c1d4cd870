"""Readings of coevolution histories per window of generations.

    python docs/coevolve/study/readings.py [--window W] [--end G] RUN_FOLDER...

For each window [a, a + W) of generations: the decisive share of the training games, the
probes' won / tied / lost (BERTeam's teams against the 28 fixed teams), the clones made, and
BERTeam's partner (the agent in most of its teams) at the window's last partner reading.
`berteam coevolve-history --every W` prints the same history in blocks too, but with the one
probe taken at each block's end; the study's windows sum every probe inside the window, which
is what this script adds.
"""
import argparse
import json

parser = argparse.ArgumentParser()
parser.add_argument("--window", type=int, default=1000)
parser.add_argument("--end", type=int, help="stop at this generation (default: the run's)")
parser.add_argument("runs", nargs="+")
args = parser.parse_args()
for run in args.runs:
    h = json.load(open(f"{run}/history.json"))
    g = h["generations"]
    end = min(args.end or len(g), len(g))
    print(f"## {run}: {len(g)} generations, {len(h.get('clones', []))} clones")
    for a in range(0, end, args.window):
        b = min(a + args.window, end)
        inside = lambda x: a <= x["generation"] < b
        games = [x for x in g if inside(x)]
        decisive = sum(x["games"] - x["ties"] for x in games) / sum(x["games"] for x in games)
        won, tied, lost = (sum(p["record"][i] for p in h.get("probes", []) if inside(p)) for i in range(3))
        share = won / max(won + tied + lost, 1)
        clones = sum(1 for c in h.get("clones", []) if inside(c))
        partners = [p for p in h.get("partners", []) if inside(p)]
        partner = f", partner {partners[-1]['agent']} {partners[-1]['share']:.2f}" if partners else ""
        print(
            f"{a}-{b - 1}: decisive {100 * decisive:.1f} %, probes {won} / {tied} / {lost} "
            f"({100 * share:.1f} % won), clones {clones}{partner}"
        )
