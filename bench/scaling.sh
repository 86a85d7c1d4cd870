#!/bin/bash
# Does one core slow down when the other works, and how close do two threads come to twice
# one? `bench ppo` and `bench coevolve` at one thread, alone and as two processes side by
# side, then `bench coevolve` at two threads; each twice, JSON into OUT (default
# /tmp/berteam-scaling). Also the core clock (bench/clock.c) before and after. Run it with
# nothing else on the machine; BENCHMARKS.md, "Why a coevolution generation stays above
# 300 ms", has its figures.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
B=${BERTEAM:-$ROOT/target/release/berteam}
O=${1:-/tmp/berteam-scaling}
mkdir -p "$O"
cc -O2 -o "$O/clock" "$ROOT/bench/clock.c"
"$O/clock" > "$O/clock-before.txt"
"$B" bench sim > "$O/sim-before.txt" 2>&1
for r in 1 2; do
  "$B" bench ppo --threads 1 --reps 5 --json > "$O/ppo-alone-$r.json"
  "$B" bench ppo --threads 1 --reps 5 --json > "$O/ppo-pairA-$r.json" &
  "$B" bench ppo --threads 1 --reps 5 --json > "$O/ppo-pairB-$r.json"
  wait
done
for r in 1 2; do
  "$B" bench coevolve --threads 1 --json > "$O/coev-alone-$r.json"
  "$B" bench coevolve --threads 1 --json > "$O/coev-pairA-$r.json" &
  "$B" bench coevolve --threads 1 --json > "$O/coev-pairB-$r.json"
  wait
  "$B" bench coevolve --threads 2 --json > "$O/coev-two-$r.json"
done
"$B" bench sim > "$O/sim-after.txt" 2>&1
"$O/clock" > "$O/clock-after.txt"
echo "outputs in $O"
