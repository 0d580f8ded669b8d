#!/usr/bin/env bash
# Regenerate every table of BENCHMARKS.md into bench/results/ (each file starts with the machine,
# date, commit and command that made it). Run from anywhere; takes hours in full.
#
#   bench/run_all.sh           # the full set, as BENCHMARKS.md reports it
#   BASELINE=../base bench/run_all.sh   # with bench.pipeline's side-by-side speed rows against
#                              # the checkout ../base (git worktree add ../base cf25a99)
#   bench/run_all.sh --quick   # every benchmark in its smallest form (a few minutes): checks the
#                              # harness works, the figures are not for quoting
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[[ "${1:-}" == "--quick" ]] && quick=1

run() { echo "+ $*" >&2; "$@"; }

if (( quick )); then
  run python -m bench.throughput --quick
  run python -m bench.pipeline --runs 2 --family-size 2
  run python -m bench.ablation --quick --out bench/results/ablation-quick
  run python -m bench.quality --runs 2
  run python -m bench.peers --quick --out bench/results/peers-quick --no-create-venv
  run python -m bench.fuzz --minutes 1
  run python -m bench.time --quick
  run python -m bench.replan --cases 5 --unhurried 2 --overrun-cases 2 --plan-runs 2 \
      --out bench/results
  run python -m bench.fleet --flights 5 --workers 2 --result fleet-quick
  run python -m bench.terrain3d --maps 1 --runs 1 --half held-out
  run python bench/scale.py --case national-900 --repeat 1
else
  run python -m bench.throughput --repeats 5
  run python -m bench.pipeline --runs 30 ${BASELINE:+--baseline "$BASELINE"}
  run python -m bench.ablation --runs 30
  run python -m bench.ablation --family 10 --family3d 10 --runs 3
  run python -m bench.quality --runs 30
  run python -m bench.peers --scenario paper-2d --scenario paper-3d --runs 30 --budget paper \
      --out bench/results/peers-paper
  run python -m bench.peers --scenario paper-3d --runs 10 --budget long --no-ompl \
      --out bench/results/peers-long
  run python -m bench.peers --scenario family --family-size 10 --runs 3 --budget paper \
      --out bench/results/peers-family
  run python -m bench.peers --scenario paper-2d --scenario paper-3d --runs 10 --budget cpu \
      --no-ompl --out bench/results/peers-cpu
  run python -m bench.fuzz --minutes 10
  run python -m bench.time --skip-family --repeats 7
  run python -m bench.time --timed-seeds
  run python -m bench.replan --cases 100 --unhurried 10 --overrun-cases 20 --plan-runs 20
  run python -m bench.fleet --flights 20 50 100 --workers 2
  run python -m bench.terrain3d --maps 12 --runs 30 --half held-out
  run python bench/scale.py --repeat 3
fi
echo "results in bench/results/" >&2
