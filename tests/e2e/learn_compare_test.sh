#!/usr/bin/env bash
# e2e_learn_c1_vs_single: the distributed system (replay, learner, 2 actors as processes over
# DDS) and the single-process trainer learn the same task from the same config and seed: TD3
# 64-64 on C1 for 250k environment steps. Both must pass the same bar (final evaluation on 20
# test trials: mean final error below 1.5 m, the bar of learn_c1_td3_small, where the untrained
# policy ends more than 3 m away; at most 2 crashes) and end within 1 m of each other. Same code
# path apart from the transport. The single process is bit-reproducible (0.61 m, no crash); the
# distributed run is not (timing decides what is in the replay when): 0.32, 0.62, 0.83 (one
# crash) and 1.02 m in four runs, the last two on a machine loaded by other jobs. At 150k steps
# both were still mid-way (distributed 0.48-1.58 m against the single process's 1.22 m).
#   learn_compare_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
source "$(dirname "${BASH_SOURCE[0]}")/run_lib.sh"
setup_run 7
sets=(--set 'trainer { total_steps: 250000 eval_interval_steps: 0 checkpoint_interval_steps: 0 eval_episodes: 20 }')
cfg="$src/deploy/configs/td3_small.pbtxt"

t0=$SECONDS
"$bin/learner/skyforge_train" -c "$cfg" "${sets[@]}" --run-dir "$tmp/single" > "$tmp/single.log" 2>&1 ||
  fail "single-process trainer failed: $(tail -3 "$tmp/single.log")"
t1=$SECONDS
SKYFORGE_BIN="$bin" "$src/deploy/launch.sh" -c "$cfg" --actors 2 --domain "$domain" --run-dir "$tmp/dist" "${sets[@]}" \
  > "$tmp/dist.log" 2>&1 &
launcher_pid=$!
wait "$launcher_pid"; rc=$?; launcher_pid=""
t2=$SECONDS
[[ $rc -eq 0 ]] || fail "distributed run exited $rc: $(tail -5 "$tmp/dist.log")"

last() { tail -1 "$1/eval.csv"; }   # env_steps,stage,episodes,success_rate,mean_return,std_return,mean_error,...
read -r s_ret s_err s_crash < <(last "$tmp/single" | awk -F, '{print $5, $7, $9}')
read -r d_ret d_err d_crash < <(last "$tmp/dist" | awk -F, '{print $5, $7, $9}')
echo "single-process: return $s_ret, final error $s_err m, crashes $s_crash ($(( t1 - t0 )) s)"
echo "distributed:    return $d_ret, final error $d_err m, crashes $d_crash ($(( t2 - t1 )) s)"
for who in single dist; do
  [[ -s "$tmp/$who/checkpoints/policy_final.pb" ]] || fail "$who: no final checkpoint"
done
[[ "$s_crash" -le 2 && "$d_crash" -le 2 ]] || fail "more than 2 crashes in 20 trials of the final evaluation"
awk -v s="$s_err" -v d="$d_err" 'BEGIN { exit !(s < 1.5 && d < 1.5 && (s - d < 1 && d - s < 1)) }' ||
  fail "final errors not both below 1.5 m and within 1 m of each other"
echo "PASS"
