#!/usr/bin/env bash
# Starts a local distributed Skyforge run from one config: skyforge_replay, skyforge_learner,
# N x skyforge_actor and skyforge_monitor (CSV), each a separate process talking over DDS on
# one domain. Ctrl-C / SIGTERM stops every process cleanly (SIGTERM, then SIGKILL after a
# grace period); the run also ends when the learner finishes (trainer.total_steps). A process
# that ends any other way than a clean stop (killed, crashed, or exiting with an error such as a
# failed worker thread; at most --max-restarts restarts in all, default 10) is restarted: an
# actor rejoins with the current weights and stage; the replay reloads its snapshot
# (RUN_DIR/replay); the learner resumes from its newest checkpoint
# (RUN_DIR/checkpoints/learner_<updates>.ckpt). Exit status 2 (a configuration or resume error,
# which a restart would only repeat) stops the run; so does the replay stopping cleanly (status
# 0 or 130: someone stopped it), while an actor or the monitor stopped that way is left stopped.
# --restart-delay S waits S seconds before each restart (default 0). --resume continues a
# stopped run in --run-dir the same way.
#
# Run directory: --run-dir DIR, else the config's trainer.run_dir, else a fresh
# runs/<name>/<UTC time> (runs/<name>/latest points at the newest; --resume with no --run-dir
# continues it). A directory that already holds a run (metrics.csv, episodes.csv, eval.csv,
# checkpoints/ or replay/) is refused unless --resume continues it or --overwrite replaces it.
#
# Watchdog (--watchdog S, default 300, 0 = off): a process that is alive but does nothing is
# restarted as if it had been killed. Read from the monitor's CSVs once training has begun (the
# learner reported an update): no learner stats for S seconds restarts the learner, no replay
# stats the replay, none of either the monitor; no update and no insert for S seconds while both
# report restarts the replay, and the learner the next time. S must exceed the longest pause a
# healthy run makes (an in-run evaluation). Each restart is reported and counts toward
# --max-restarts. Shared-memory files that no live process owns (Fast DDS's `fastdds shm
# clean`) are removed at launch and again after the run stops.
#
# --dashboard [PORT|HOST:PORT]: the run's monitor also serves the live dashboard (skyforge_monitor
# --http: a web page of training curves, curriculum, actors, replay and learner, and its JSON at
# /api/state and /api/history) at http://127.0.0.1:PORT/ (default port 8080; only this machine
# unless HOST says otherwise: the page has no authentication). Its URL is printed once it serves;
# a port already in use is an error (exit status 2) before anything starts.
#
# --foxglove [PORT|HOST:PORT]: the run's monitor also serves the run to Foxglove (skyforge_monitor
# --foxglove: the Foxglove WebSocket protocol, every topic plus 3-D and plot channels) at
# ws://127.0.0.1:PORT (default port 8765; only this machine unless HOST says otherwise). In
# Foxglove: Open connection, Foxglove WebSocket, that URL (printed once it serves).
#
# --ros2: every process also publishes its topics under ROS 2's names (rt/skyforge/<topic>, type
# skyforge_msgs::msg::dds_::<Type>_, the skyforge_msgs package generated in BUILD/idl/), so
# ROS 2 tools on the same domain see /skyforge/<topic> (README "Look at a run").
#
# --record [TOPICS]: record the run to RUN_DIR/recording.mcap (skyforge_monitor --record, a
# process of the run named recorder: MCAP, which Foxglove opens; README "Look at a run").
# TOPICS: comma-separated topic names or 'all' (default: the stats topics, the stage and the
# evaluations). A restarted recorder writes recording.1.mcap, .2, ...; --resume adds files too.
#
#   deploy/launch.sh -c deploy/configs/td3_small.pbtxt [--actors N] [--domain D] [--run-dir DIR]
#                    [--set SNIPPET]... [--profile skyforge_local|skyforge_udp_only] [--watch]
#                    [--grace SECONDS] [--max-restarts N] [--restart-delay S] [--secure DIR] [--insecure]
#                    [--resume | --overwrite] [--watchdog SECONDS] [--dashboard [PORT|HOST:PORT]]
#                    [--foxglove [PORT|HOST:PORT]] [--record [TOPICS]] [--ros2]
#
# --secure DIR: DDS Security for every process (authentication, access control, encryption)
# with the files deploy/security.sh made in DIR (docs/DEPLOY.md "Secure mode"); actor <id> uses
# DIR/actor_<id>/ when there is one (deploy/security.sh --actors N), else DIR/actor/. A profile that
# reaches other hosts (skyforge_lan, skyforge_ds_client) needs --secure, or --insecure to run
# plain mode there anyway (docs/DEPLOY.md "What plain mode allows").
#
# Output: the learner's run directory (metrics.csv, episodes.csv, eval.csv, checkpoints/),
# with logs/ (one log per process) and monitor/ (actors.csv, replay.csv, learner.csv,
# participants.csv). Exit status: the learner's (0 done, 130 interrupted), or 1 when another
# process failed.
set -uo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKYFORGE_BIN:-$root/build/release}"
config="" domain="${SKYFORGE_DOMAIN:-}" run_dir="" actors="" profile="skyforge_local" watch=0 grace=15 max_restarts=10
secure="" resume=0 overwrite=0 restart_delay=0 insecure=0 watchdog=300 dashboard="" record="" foxglove="" ros2=0
sets=()
qos="${SKYFORGE_QOS_FILE:-$root/deploy/qos/skyforge_qos.xml}"

usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "${BASH_SOURCE[0]}"; }
die() { echo "launch.sh: $*" >&2; exit 2; }

while [[ $# -gt 0 ]]; do
  case "$1" in
    -c|--config) config="${2:?}"; shift 2 ;;
    --actors) actors="${2:?}"; shift 2 ;;
    --domain) domain="${2:?}"; shift 2 ;;
    --run-dir) run_dir="${2:?}"; shift 2 ;;
    --set) sets+=("${2:?}"); shift 2 ;;
    --profile) profile="${2:?}"; shift 2 ;;
    --qos) qos="${2:?}"; shift 2 ;;
    --watch) watch=1; shift ;;
    --grace) grace="${2:?}"; shift 2 ;;
    --max-restarts) max_restarts="${2:?}"; shift 2 ;;
    --secure) secure="${2:?}"; shift 2 ;;
    --resume) resume=1; shift ;;
    --overwrite) overwrite=1; shift ;;
    --insecure) insecure=1; shift ;;
    --ros2) ros2=1; shift ;;
    --restart-delay) restart_delay="${2:?}"; shift 2 ;;
    --watchdog) watchdog="${2:?}"; shift 2 ;;
    --dashboard)  # an optional value: a port, or host:port
      if [[ $# -ge 2 && "$2" =~ ^([^-][^[:space:]]*:)?[0-9]+$ ]]; then dashboard="$2"; shift 2; else dashboard=8080; shift; fi ;;
    --foxglove)  # an optional value: a port, or host:port
      if [[ $# -ge 2 && "$2" =~ ^([^-][^[:space:]]*:)?[0-9]+$ ]]; then foxglove="$2"; shift 2; else foxglove=8765; shift; fi ;;
    --record)  # an optional value: topics (names, commas) or 'all'
      if [[ $# -ge 2 && "$2" =~ ^[a-z_/]+(,[a-z_/]+)*$ ]]; then record="$2"; shift 2; else record=default; shift; fi ;;
    -h|--help) usage; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done

for b in replay/skyforge_replay learner/skyforge_learner actor/skyforge_actor monitor/skyforge_monitor learner/skyforge_train; do
  [[ -x "$bin/$b" ]] || die "missing $bin/$b: build first (deploy/build.sh) or set SKYFORGE_BIN"
done
[[ -z "$config" || -f "$config" ]] || die "config file '$config' not found"
[[ -f "$qos" ]] || die "QoS file '$qos' not found"
if [[ -n "$secure" ]]; then
  [[ -d "$secure" ]] || die "--secure: '$secure' is not a directory (create it with deploy/security.sh $secure)"
  secure="$(cd "$secure" && pwd)"
fi
if [[ -n "$actors" ]]; then
  [[ "$actors" =~ ^[0-9]+$ && "$actors" -ge 1 && "$actors" -le 256 ]] || die "--actors must be 1..256, got '$actors'"
  sets+=("distributed { num_actors: $actors }")
fi
if [[ -z "$domain" ]]; then domain=$(( 10 + RANDOM % 200 )); fi
[[ "$restart_delay" =~ ^[0-9]+([.][0-9]+)?$ ]] || die "--restart-delay must be seconds >= 0, got '$restart_delay'"
[[ "$domain" =~ ^[0-9]+$ && "$domain" -le 232 ]] || die "--domain must be 0..232, got '$domain'"
[[ "$watchdog" =~ ^[0-9]+$ ]] || die "--watchdog must be whole seconds >= 0, got '$watchdog'"
# listen_address OPTION VALUE: VALUE as HOST:PORT (host 127.0.0.1 by default) in $listen, checked
# and probed: something already answering there is an error now rather than after the run has
# started (the monitor itself refuses a port it cannot bind, which stops the run).
listen_address() {
  local option="$1" value="$2" host port probe
  [[ "$value" == *:* ]] || value="127.0.0.1:$value"
  host="${value%:*}" port="${value##*:}"
  [[ "$port" =~ ^[0-9]+$ && "$port" -ge 1 && "$port" -le 65535 ]] || die "$option: port must be 1..65535, got '$port'"
  probe="$host"; [[ "$probe" == 0.0.0.0 || "$probe" == "[::]" ]] && probe=127.0.0.1
  if (exec 3<>"/dev/tcp/${probe#[}/$port") 2>/dev/null; then
    die "$option: port $port on $host is already in use (choose another: $option PORT)"
  fi
  listen="$value"
}
dash_url="" fox_url=""
if [[ -n "$dashboard" ]]; then
  listen_address --dashboard "$dashboard"; dashboard="$listen"; dash_url="http://$dashboard/"
fi
if [[ -n "$foxglove" ]]; then
  listen_address --foxglove "$foxglove"; foxglove="$listen"; fox_url="ws://$foxglove"
  [[ "$foxglove" != "$dashboard" ]] || die "--foxglove and --dashboard need two ports"
fi

common=(--domain "$domain" --qos "$qos" --profile "$profile")
[[ -n "$config" ]] && common+=(--config "$config")
for s in "${sets[@]}"; do common+=(--set "$s"); done

# Resolve the config once (validates it, and gives the actor count and run name).
resolved="$("$bin/learner/skyforge_train" "${common[@]:6}" --print-config 2>&1)" || { echo "$resolved" >&2; exit 2; }
[[ -n "$secure" ]] && common+=(--security "$secure")  # after the slice above: skyforge_train has no DDS
[[ $insecure -eq 1 ]] && common+=(--insecure)
[[ $ros2 -eq 1 ]] && common+=(--ros2)
n_actors=$(awk '/^distributed \{/{d=1} d && /num_actors:/{print $2; exit}' <<<"$resolved")
n_actors="${n_actors:-2}"
name=$(awk -F'"' '/^name:/{print $2; exit}' <<<"$resolved")
# Every process's files, checked before anything starts: actor <id> uses actor_<id>/ when the
# directory has it, else the shared actor/ (as the processes pick, common/dds/src/dds.cpp). With a
# revocation list, a revoked or expired identity (or an expired list) is named here rather
# than left to fail at start with Fast DDS's reasonless error.
secure_check() {
  local ids=(replay learner monitor) a id f
  for (( a = 0; a < n_actors; a++ )); do
    if [[ -d "$secure/actor_$a" ]]; then ids+=("actor_$a"); else ids+=(actor); fi
  done
  for f in identity_ca.pem permissions_ca.pem governance.p7s; do
    [[ -s "$secure/$f" ]] || die "--secure: $secure/$f missing (run deploy/security.sh $secure)"
  done
  local crl="$secure/identity_crl.pem" why
  for id in $(printf '%s\n' "${ids[@]}" | sort -u); do
    for f in cert.pem key.pem permissions.p7s; do
      [[ -s "$secure/$id/$f" ]] || die "--secure: $secure/$id/$f missing (run deploy/security.sh $secure; --actors $n_actors for one identity per actor)"
    done
    [[ -s "$crl" ]] && command -v openssl >/dev/null || continue
    why="$(openssl verify -CAfile "$secure/identity_ca.pem" -CRLfile "$crl" -crl_check "$secure/$id/cert.pem" 2>&1)" ||
      die "--secure: $secure/$id/cert.pem is refused with identity_crl.pem ($(grep -m1 '^error' <<<"$why")): re-issue it (deploy/security.sh $secure --actors $n_actors) or rerun deploy/security.sh $secure if the list expired"
  done
}
[[ -n "$secure" ]] && secure_check
# The run directory (learner/include/skyforge/learner/run_dir.h has the same rules): --run-dir,
# else trainer.run_dir, else a fresh runs/<name>/<UTC time> with runs/<name>/latest pointing at
# it (and --resume continues runs/<name>/latest). One that already holds a run is refused
# unless --resume (continue it) or --overwrite (replace it). Checked before anything is created.
run_files() {  # the run files in $1, space separated (none: empty)
  local f held=""
  for f in metrics.csv episodes.csv eval.csv; do [[ -e "$1/$f" ]] && held+="${held:+, }$f"; done
  for f in checkpoints replay; do [[ -n "$(ls -A "$1/$f" 2>/dev/null)" ]] && held+="${held:+, }$f/"; done
  printf '%s' "$held"
}
[[ $resume -eq 1 && $overwrite -eq 1 ]] && die "--resume and --overwrite exclude each other"
if [[ -z "$run_dir" ]]; then
  run_dir=$(awk -F'"' '/^trainer \{/{t=1} t && /run_dir:/{print $2; exit}' <<<"$resolved")
fi
fresh_base=""
if [[ -z "$run_dir" ]]; then
  fresh_base="runs/${name:-skyforge}"
  if [[ $resume -eq 1 ]]; then run_dir="$fresh_base"; fi
fi
# A base of timestamped runs means its latest run.
if [[ -n "$run_dir" && -L "$run_dir/latest" && ! -e "$run_dir/checkpoints" ]]; then run_dir="$run_dir/latest"; fi
if [[ $resume -eq 1 ]]; then  # the run must be there
  [[ -d "$run_dir" ]] || die "--resume: no run directory $run_dir"
  compgen -G "$run_dir/checkpoints/learner_*.ckpt" >/dev/null || die "--resume: no learner checkpoint in $run_dir/checkpoints"
elif [[ -n "$run_dir" ]]; then
  held="$(run_files "$run_dir")"
  if [[ -n "$held" ]]; then
    [[ $overwrite -eq 1 ]] || die "run directory $run_dir already holds a run ($held): pass --resume to continue it, --overwrite to replace it, or another --run-dir"
    echo "skyforge: --overwrite: removing the run in $run_dir ($held)"
    rm -rf "${run_dir:?}"/{checkpoints,replay,monitor,logs,eval} || die "--overwrite: cannot clear $run_dir"
    rm -f "$run_dir"/{config.pbtxt,metrics.csv,episodes.csv,eval.csv} "$run_dir"/recording*.mcap
  fi
else  # a fresh directory; mkdir is atomic, so two launches in one second get two names
  mkdir -p "$fresh_base" || die "cannot create $fresh_base"
  stamp="$(date -u +%Y%m%d-%H%M%S)" n=1
  run_dir="$fresh_base/$stamp"
  until mkdir "$run_dir" 2>/dev/null; do
    n=$(( n + 1 )); run_dir="$fresh_base/$stamp-$n"
    [[ $n -lt 100 ]] || die "cannot create a run directory under $fresh_base"
  done
  ln -sfn "$(basename "$run_dir")" "$fresh_base/.latest.$$" && mv -Tf "$fresh_base/.latest.$$" "$fresh_base/latest" ||
    die "cannot point $fresh_base/latest at $run_dir"
fi
mkdir -p "$run_dir/logs" "$run_dir/monitor" || die "cannot create $run_dir"
logs="$run_dir/logs"

# Shared-memory port and segment files whose owner is dead (a SIGKILLed process's, of this run or
# an earlier one): Fast DDS would otherwise reuse them (docs/DDS.md "Known problems").
shm_clean() { command -v fastdds >/dev/null 2>&1 && fastdds shm clean >/dev/null 2>&1; return 0; }
shm_clean

pids=() names=() cmds=()
start() {  # start NAME CMD... : own process group, so a terminal Ctrl-C reaches only this script
  local n="$1"; shift
  setsid "$@" >"$logs/$n.log" 2>&1 </dev/null &
  pids+=("$!"); names+=("$n"); cmds+=("$(printf '%q ' "$@")")
}
restarts=0

stopping=0
stop_all() {
  [[ $stopping -eq 1 ]] && return
  stopping=1
  local i
  for i in "${!pids[@]}"; do [[ -n "${pids[$i]}" ]] && kill -TERM "${pids[$i]}" 2>/dev/null; done
  local deadline=$(( SECONDS + grace ))
  for i in "${!pids[@]}"; do
    [[ -n "${pids[$i]}" ]] || continue
    while kill -0 "${pids[$i]}" 2>/dev/null && [[ $SECONDS -lt $deadline ]]; do sleep 0.1; done
    if kill -0 "${pids[$i]}" 2>/dev/null; then
      echo "launch.sh: ${names[$i]} (pid ${pids[$i]}) did not stop in ${grace} s: killing it" >&2
      kill -KILL "${pids[$i]}" 2>/dev/null
    fi
  done
  for i in "${!pids[@]}"; do [[ -n "${pids[$i]}" ]] && wait "${pids[$i]}" 2>/dev/null; done
}
interrupted=0
trap 'interrupted=1' INT TERM

echo "skyforge: domain $domain, $n_actors actors, profile $profile, run dir $run_dir"
[[ -n "$secure" ]] && echo "skyforge: secure mode (DDS Security), files in $secure"
[[ $ros2 -eq 1 ]] && echo "skyforge: ROS 2 names on: /skyforge/<topic> on ROS_DOMAIN_ID=$domain (types: the skyforge_msgs package in $bin/idl/skyforge_msgs)"
# The learner resumes from its newest checkpoint when there is one (a restart, or --resume).
learner_resume() { compgen -G "$run_dir/checkpoints/learner_*.ckpt" >/dev/null && printf ' --resume %q' "$run_dir"; }
if [[ $resume -eq 1 ]]; then
  echo "skyforge: resuming the run in $run_dir"
else
  rm -f "$run_dir"/replay/replay_*.ckpt  # a new run starts with an empty replay
  rm -f "$run_dir"/monitor/*.csv        # and new monitor files (a restarted monitor appends)
fi
start replay "$bin/replay/skyforge_replay" "${common[@]}" --snapshot-dir "$run_dir/replay"
if [[ $resume -eq 1 ]]; then
  start learner "$bin/learner/skyforge_learner" "${common[@]}" --run-dir "$run_dir" --resume "$run_dir"
  cmds[1]="$(printf '%q ' "$bin/learner/skyforge_learner" "${common[@]}" --run-dir "$run_dir")"  # restarts add it
else
  start learner "$bin/learner/skyforge_learner" "${common[@]}" --run-dir "$run_dir"
fi
for (( a = 0; a < n_actors; a++ )); do
  start "actor_$a" "$bin/actor/skyforge_actor" "${common[@]}" --actor-id "$a"
done
start monitor "$bin/monitor/skyforge_monitor" --domain "$domain" --qos "$qos" --profile "$profile" ${secure:+--security "$secure"} \
  --csv-dir "$run_dir/monitor" --quiet ${dashboard:+--http "$dashboard"} ${foxglove:+--foxglove "$foxglove"}
monitor_pid="${pids[-1]}"
if [[ -n "$record" ]]; then
  record_topics=(); [[ "$record" != default ]] && record_topics=(--topics "$record")
  start recorder "$bin/monitor/skyforge_monitor" --domain "$domain" --qos "$qos" --profile "$profile" \
    ${secure:+--security "$secure"} --record "$run_dir/recording.mcap" "${record_topics[@]}"
  echo "skyforge: recording to $run_dir/recording.mcap (MCAP: open it in Foxglove, or replay it with skyforge_monitor --replay)"
fi
if [[ -n "$dash_url" ]]; then  # the URL once the monitor serves it (if it fails, the loop below says why)
  for (( i = 0; i < 100; i++ )); do
    grep -q "dashboard at" "$logs/monitor.log" 2>/dev/null && { echo "skyforge: dashboard at $dash_url (JSON: ${dash_url}api/state, ${dash_url}api/history)"; break; }
    kill -0 "$monitor_pid" 2>/dev/null || break
    sleep 0.1
  done
fi
if [[ -n "$fox_url" ]]; then
  for (( i = 0; i < 100; i++ )); do
    grep -q "foxglove: serving" "$logs/monitor.log" 2>/dev/null && { echo "skyforge: Foxglove at $fox_url (in Foxglove: Open connection, Foxglove WebSocket, $fox_url)"; break; }
    kill -0 "$monitor_pid" 2>/dev/null || break
    sleep 0.1
  done
fi
view_pid=""
if [[ $watch -eq 1 ]]; then
  "$bin/monitor/skyforge_monitor" --domain "$domain" --qos "$qos" --profile "$profile" ${secure:+--security "$secure"} &
  view_pid=$!
else
  tail -n +1 -F "$logs/learner.log" 2>/dev/null &
  view_pid=$!
fi

# The watchdog (--watchdog): judged every 2 s from the last rows and the ages of the monitor's CSVs.
wd_sig="" wd_progress=$SECONDS wd_started=0 wd_turn=0 wd_next=0
csv_last() {  # csv_last FILE COLUMN: that column of the last row
  local c; c=$(head -n 1 "$1" 2>/dev/null | tr ',' '\n' | grep -n -x "$2" | cut -d: -f1)
  [[ -n "$c" ]] && tail -n 1 "$1" | cut -d, -f"$c"
}
age_of() { local m; m=$(stat -c %Y "$1" 2>/dev/null) || { echo 0; return; }; echo $(( $(date +%s) - m )); }
watchdog_restart() {  # watchdog_restart NAME REASON: SIGKILL it; the loop below restarts it
  local i
  for i in "${!names[@]}"; do
    [[ "${names[$i]}" == "$1" && -n "${pids[$i]}" ]] || continue
    echo "launch.sh: watchdog: $2; restarting the $1" >&2
    kill -KILL "${pids[$i]}" 2>/dev/null
  done
}
watchdog_check() {
  [[ $watchdog -gt 0 && $SECONDS -ge $wd_next ]] || return 0
  wd_next=$(( SECONDS + 2 ))
  local mon="$run_dir/monitor" upd ins
  upd=$(csv_last "$mon/learner.csv" updates); ins=$(csv_last "$mon/replay.csv" inserted)
  [[ -n "$upd" && "$upd" =~ ^[0-9]+$ && "$upd" -gt 0 ]] && wd_started=1
  if [[ $wd_started -eq 0 || "$upd/$ins" != "$wd_sig" ]]; then wd_sig="$upd/$ins"; wd_progress=$SECONDS; fi
  [[ $wd_started -eq 1 ]] || return 0  # warm-up: nothing to judge yet
  local la ra aa victim="" why=""
  la=$(age_of "$mon/learner.csv"); ra=$(age_of "$mon/replay.csv"); aa=$(age_of "$mon/actors.csv")
  if [[ $la -gt $watchdog && $ra -gt $watchdog && $aa -gt $watchdog ]]; then
    victim=monitor why="the monitor wrote no stats for ${la} s"
  elif [[ $la -gt $watchdog ]]; then
    victim=learner why="no learner stats for ${la} s"
  elif [[ $ra -gt $watchdog ]]; then
    victim=replay why="no replay stats for ${ra} s"
  elif [[ $(( SECONDS - wd_progress )) -gt $watchdog ]]; then
    victim=replay; [[ $(( wd_turn % 2 )) -eq 1 ]] && victim=learner
    wd_turn=$(( wd_turn + 1 ))
    why="no update and no insert for $(( SECONDS - wd_progress )) s (updates $upd, inserted $ins)"
  fi
  [[ -n "$victim" ]] || return 0
  watchdog_restart "$victim" "$why"
  wd_progress=$SECONDS wd_next=$(( SECONDS + watchdog ))  # the restarted process's time to recover
}

# Wait for the learner to finish, a process to fail, or a signal.
status=0 failed=""
while true; do
  if [[ $interrupted -eq 1 ]]; then status=130; break; fi
  for i in "${!pids[@]}"; do
    [[ -n "${pids[$i]}" ]] || continue  # stopped on purpose, not restarted
    if ! kill -0 "${pids[$i]}" 2>/dev/null; then
      wait "${pids[$i]}"; rc=$?
      # The learner ending on its own (done: 0, interrupted: 130) ends the run.
      if [[ "${names[$i]}" == learner && ( $rc -eq 0 || $rc -eq 130 ) ]]; then status=$rc; break 2; fi
      # A clean stop of another process (0, or 130 for SIGINT): someone stopped it. Without the
      # replay the run cannot go on; an actor or the monitor is left stopped.
      if [[ $rc -eq 0 || $rc -eq 130 ]]; then
        if [[ "${names[$i]}" == replay ]]; then failed="replay stopped (exit status $rc) while the learner ran"; break 2; fi
        echo "launch.sh: ${names[$i]} stopped (exit status $rc); not restarting it" >&2
        pids[$i]=""
        continue
      fi
      # A configuration or resume error (2) would only repeat: it stops the run.
      if [[ $rc -eq 2 ]]; then
        failed="${names[$i]} exited with status 2 (configuration or resume error); its log ends: $(tail -n 1 "$logs/${names[$i]}.log" 2>/dev/null)"
        break 2
      fi
      # Anything else (killed or crashed: status > 128; an error: 1): restart it. An actor
      # rejoins with the current weights and stage (transient-local), the replay reloads its
      # snapshot, the learner resumes from its checkpoint.
      if [[ $restarts -lt $max_restarts ]]; then
        restarts=$(( restarts + 1 ))
        extra=""
        [[ "${names[$i]}" == learner ]] && extra="$(learner_resume)"
        echo "launch.sh: ${names[$i]} exited with status $rc; restarting it ($restarts of $max_restarts restarts)${extra:+ with$extra}" >&2
        echo "--- restarted by launch.sh after exit status $rc ---" >>"$logs/${names[$i]}.log"
        # (bash sleeps, then becomes the process: the pid stays the same.)
        setsid bash -c 'sleep "$0"; eval "exec $1"' "$restart_delay" "${cmds[$i]}${extra}" \
          >>"$logs/${names[$i]}.log" 2>&1 </dev/null &
        pids[$i]=$!
        continue
      fi
      failed="${names[$i]} exited with status $rc"
      break 2
    fi
  done
  watchdog_check
  sleep 0.2
done
# The learner's last lines (its final evaluation and summary) come while it stops: the view is
# stopped first, so they are printed from the log afterwards, from where the view had got to
# (the size taken before the view stops: a line may show twice, none is lost).
shown=$(stat -c %s "$logs/learner.log" 2>/dev/null || echo 0)
[[ -n "$view_pid" ]] && { kill -TERM "$view_pid" 2>/dev/null; wait "$view_pid" 2>/dev/null; }
stop_all
shm_clean
if [[ $watch -eq 1 ]]; then  # the monitor view showed no learner lines: the summary alone
  awk '/\[info\] summary$/ { s = 1; n = 0 } s { buf[n++] = $0 } END { for (i = 0; i < n; i++) print buf[i] }' "$logs/learner.log" 2>/dev/null
else
  tail -c +"$(( shown + 1 ))" "$logs/learner.log" 2>/dev/null
fi
if [[ -n "$failed" ]]; then
  echo "launch.sh: $failed (log: $logs); stopped the run" >&2
  status=1
fi
[[ $status -eq 130 ]] && echo "skyforge: interrupted; every process stopped"
echo "skyforge: results in $run_dir (metrics.csv, eval.csv, checkpoints/, logs/, monitor/)"
exit "$status"
