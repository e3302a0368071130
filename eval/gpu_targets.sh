#!/usr/bin/env bash
# Runs every GPU target measurement of the closed loop and the full-physics matches, most
# important first. Each job has a wall-clock limit, and a job that fails or runs out of time
# does not stop the ones after it. Each job writes its JSON (and its log) under OUT_DIR.
# Afterwards, eval/RESULTS.md says which figure each target is judged on.
#
#   bash eval/gpu_targets.sh [OUT_DIR] [JOB[:SECONDS] ...]
#
# OUT_DIR defaults to out/gpu_targets. The jobs, with their default limits in seconds:
#   striker:420   the striker with PLPDL, 1,024 worlds, 60 s (target: scores in >= 80%)
#   loop:240      closed-loop robot-s per wall-s at 4,096 worlds, with the physics-only
#                 baseline and the per-stage profile (target: >= 2,000 on one H100)
#   match:420     full 4v4 matches per minute at 512 and 1,024 a batch, with the abstract
#                 engine in the same run (target: >= 10 on one H100)
#   profile:300   the match frame's per-stage profile at 512 matches
#   off:420       48 matches of 2 x 60 s against a team switched off (W/D/L, goal difference)
#   robin:600     the physics round robin against the abstract engine, on the same schedule
# With no JOB, all six run in that order: at most 40 minutes by the limits (the H200 runs
# in eval/RESULTS.md suggest about 30, compiles included; the six were never run together).
# On a machine whose Python lacks mujoco, mujoco-mjx, brax or gymnasium, install them
# first (README, "Versions": tools/gpu_wheels.sh) and put them on PYTHONPATH.
set -uo pipefail
out=${1:-out/gpu_targets}
shift || true
jobs=("$@")
[ ${#jobs[@]} -gt 0 ] || jobs=(striker loop match profile off robin)
mkdir -p "$out"
py=${PYTHON:-python3}
export PYTHONPATH=${PYTHONPATH:+$PYTHONPATH:}$PWD

command_of() {
  case "$1" in
    striker) echo "$py eval/eval_scenarios.py --methods plpdl --no-video --no-progress \
      --out $out/striker name=striker start=behind_ball known_start=true worlds=1024 \
      seconds=60 physics=mjx" ;;
    loop) echo "$py eval/bench_loop.py --physics mjx --batches 4096 --frames 5 \
      --out $out/loop.json" ;;
    match) echo "$py eval/bench_match.py --engine physics --path mjx --sizes 512,1024 \
      --frames 10 --out $out/match.json" ;;
    profile) echo "$py eval/bench_match.py --engine physics --path mjx --sizes 512 \
      --frames 10 --profile --out $out/match_profile.json" ;;
    off) echo "$py eval/bench_match.py --engine physics --path mjx --per-side 4 \
      --against-off 48 --half-seconds 60 --out $out/match_against_off.json" ;;
    robin) echo "$py eval/eval_strategies.py --engine physics --path mjx --per-side 4 \
      --compare --no-progress --out $out/round_robin match.half_duration=60 \
      eval.matches_per_pairing=16 eval.batch_size=96" ;;
    *) return 1 ;;
  esac
}

declare -A limit=([striker]=420 [loop]=240 [match]=420 [profile]=300 [off]=420 [robin]=600)
seconds_of() {
  local s=${1#*:}
  [ "$s" != "$1" ] || s=${limit[${1%%:*}]:-}
  echo "$s"
}

# Every job is checked before the first runs: a mistake in the last one would otherwise
# show only after the others' device time was spent.
for job in "${jobs[@]}"; do
  name=${job%%:*}
  if ! command_of "$name" >/dev/null; then
    echo "gpu_targets: unknown job '$name' (known: ${!limit[*]})" >&2
    exit 2
  fi
  if ! [[ $(seconds_of "$job") =~ ^[1-9][0-9]*$ ]]; then
    echo "gpu_targets: job '$name': limit '${job#*:}' is not a whole number of seconds > 0" >&2
    exit 2
  fi
done

command -v nvidia-smi >/dev/null && nvidia-smi -L | tee "$out/cards.txt"
for job in "${jobs[@]}"; do
  name=${job%%:*}
  seconds=$(seconds_of "$job")
  cmd=$(command_of "$name")
  start=$(date +%s)
  timeout "$seconds" $cmd > "$out/$name.log" 2>&1
  rc=$?
  echo "$name: rc=$rc ($([ $rc = 124 ] && echo "out of time, " )$(( $(date +%s) - start )) s)" \
    | tee -a "$out/jobs.txt"
  tail -25 "$out/$name.log"
done
