#!/usr/bin/env bash
# netns_multihost: the distributed system across two network namespaces, as two hosts on one
# link (docs/DEPLOY.md). Namespace A ("server host"): deploy/discovery_server.sh, skyforge_replay
# and skyforge_learner, clients of the server through skyforge_lan + ROS_DISCOVERY_SERVER.
# Namespace B ("actor host"): two skyforge_actor and skyforge_monitor (CSV), clients through
# skyforge_ds_client with the server address written into B's copy of the QoS file. A and B are
# joined by a veth pair in a private /30; each side's UDP transport is pinned to its own veth
# address (interfaceWhiteList, as DEPLOY.md describes for a cluster NIC). Checks that it trains
# across the link: the monitor in B discovers the replay and the learner in A, transitions reach
# the replay (ReplayStats.inserted, nothing rejected) and go over the veth (its byte counters:
# the namespaces share /dev/shm, so this shows shared memory was not used between them), the
# learner updates, both actors fly weights versions > 0; then SIGTERM stops everything cleanly.
# Prints the discovery time and the transitions/s across the namespaces.
# Exit 77 (ctest SKIP) where namespaces cannot be created or entered (not root, no CAP_NET_ADMIN,
# no `ip`, a chroot where `ip netns exec` cannot remount) or the discovery server is not installed. The namespaces, the veth and every process started
# here (by PID) are removed on exit, on failure too, with the /dev/shm files those processes mapped.
#   netns_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$(cd "$1" && pwd)" src="$(cd "$2" && pwd)"

skip() { echo "SKIP: $*"; exit 77; }
command -v ip >/dev/null 2>&1 || skip "no 'ip' command (iproute2): cannot create network namespaces"
[[ $(id -u) -eq 0 ]] || skip "not root: creating network namespaces needs CAP_NET_ADMIN"
command -v fast-discovery-server >/dev/null 2>&1 || command -v fastdds >/dev/null 2>&1 ||
  skip "no Fast DDS discovery server (apt-get install fastdds-tools)"
for b in replay/skyforge_replay learner/skyforge_learner actor/skyforge_actor monitor/skyforge_monitor; do
  [[ -x "$bin/$b" ]] || { echo "FAIL: missing $bin/$b (build it first)"; exit 1; }
done

# Names and addresses from the pid: interface names <= 15 characters, a /30 inside 10.201.0.0/16.
tag="sf$(( $$ % 100000 ))"
ns_a="${tag}_a" ns_b="${tag}_b" veth_a="${tag}va" veth_b="${tag}vb"
n=$(( $$ % 16384 )); o3=$(( n / 64 )); o4=$(( (n % 64) * 4 ))
ip_a="10.201.$o3.$(( o4 + 1 ))" ip_b="10.201.$o3.$(( o4 + 2 ))"
port=$(( 11811 + $$ % 1000 ))
domain=$(( 20 + ($$ + 29) % 200 ))
tmp="$(mktemp -d)"
run="$tmp/run"
mkdir -p "$run/logs" "$run/monitor"

pids=() names=() shm_files=()
made_ns=0
note_shm() {  # the /dev/shm files our running processes have mapped (removed at the end if left)
  local p f
  for p in "${pids[@]}"; do
    [[ -r /proc/$p/maps ]] || continue
    while read -r f; do shm_files+=("$f"); done < <(grep -o '/dev/shm/[^ ]*' "/proc/$p/maps" 2>/dev/null | sort -u)
  done
}
cleanup() {
  local i p deadline
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  deadline=$(( SECONDS + 15 ))
  for p in "${pids[@]}"; do
    while kill -0 "$p" 2>/dev/null && [[ $SECONDS -lt $deadline ]]; do sleep 0.1; done
    kill -0 "$p" 2>/dev/null && { echo "cleanup: pid $p did not stop: SIGKILL"; kill -KILL "$p" 2>/dev/null; }
  done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
  local left=0
  for f in $(printf '%s\n' "${shm_files[@]}" | sort -u); do
    [[ -e "$f" ]] && { rm -f "$f"; left=$(( left + 1 )); }
  done
  [[ $left -gt 0 ]] && echo "cleanup: removed $left shared-memory files left by this test's processes"
  if [[ $made_ns -eq 1 ]]; then
    ip link del "$veth_a" 2>/dev/null
    ip netns del "$ns_a" 2>/dev/null
    ip netns del "$ns_b" 2>/dev/null
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$run"/logs/*.log; do echo "--- $f"; tail -n 8 "$f"; done
  exit 1
}

# ---- the two "hosts" ----
if ! ip netns add "$ns_a" 2>"$tmp/ns.err"; then skip "cannot create a network namespace: $(cat "$tmp/ns.err")"; fi
made_ns=1
# `ip netns exec` needs to make / a slave mount and remount /sys, which a chroot or a restricted
# container does not allow: then the namespaces cannot be used here (skip, not fail).
if ! ip netns exec "$ns_a" true 2>"$tmp/ns.err"; then skip "cannot enter a network namespace (ip netns exec): $(head -c 300 "$tmp/ns.err")"; fi
ip netns add "$ns_b" || fail "cannot create namespace $ns_b"
ip link add "$veth_a" type veth peer name "$veth_b" || skip "cannot create a veth pair (no veth support?)"
ip link set "$veth_a" netns "$ns_a" && ip link set "$veth_b" netns "$ns_b" || fail "cannot move the veth ends"
for side in "a $ns_a $veth_a $ip_a" "b $ns_b $veth_b $ip_b"; do
  read -r _ ns dev addr <<<"$side"
  ip netns exec "$ns" ip link set lo up &&
    ip netns exec "$ns" ip addr add "$addr/30" dev "$dev" &&
    ip netns exec "$ns" ip link set "$dev" up || fail "cannot configure $dev in $ns"
done
for (( i = 0; i < 50; i++ )); do  # both ends up with carrier (no ping here: iputils-ping is not installed)
  ip -n "$ns_a" link show dev "$veth_a" | grep -q LOWER_UP && ip -n "$ns_b" link show dev "$veth_b" | grep -q LOWER_UP && break
  sleep 0.1
done
ip -n "$ns_b" link show dev "$veth_b" | grep -q LOWER_UP || fail "the veth did not come up"
# Raise the socket buffer caps in each namespace to what the transports ask for (DEPLOY.md).
for ns in "$ns_a" "$ns_b"; do
  ip netns exec "$ns" sysctl -q -w net.core.rmem_max=4194304 net.core.wmem_max=4194304 >/dev/null 2>&1 || true
done

# ---- per-host QoS copies: UDP pinned to the host's veth address; B's client profile -> A ----
pin() {  # pin SRC DST IP [SERVER_IP SERVER_PORT]
  sed -e "/<transport_id>skyforge_udp_lan<\/transport_id>/{n;s|<type>UDPv4</type>|<type>UDPv4</type><interfaceWhiteList><address>$3</address><address>127.0.0.1</address></interfaceWhiteList>|}" \
    "$1" >"$2"
  if [[ $# -ge 5 ]]; then
    sed -i -e "/<udpv4>/,/<\/udpv4>/{s|<address>127.0.0.1</address>|<address>$4</address>|;s|<port>11811</port>|<port>$5</port>|}" "$2"
  fi
}
qos_a="$tmp/qos_a.xml" qos_b="$tmp/qos_b.xml"
pin "$src/deploy/qos/skyforge_qos.xml" "$qos_a" "$ip_a"
pin "$src/deploy/qos/skyforge_qos.xml" "$qos_b" "$ip_b" "$ip_a" "$port"
grep -q "<address>$ip_a</address><address>127.0.0.1</address></interfaceWhiteList>" "$qos_a" || fail "could not pin the NIC in $qos_a"
grep -q "<address>$ip_b</address><address>127.0.0.1</address></interfaceWhiteList>" "$qos_b" || fail "could not pin the NIC in $qos_b"
[[ $(grep -c "<address>$ip_a</address>" "$qos_b") -eq 1 && $(grep -c "<port>$port</port>" "$qos_b") -eq 1 ]] ||
  fail "could not set the discovery server address in $qos_b"

now_ms() { date +%s%3N; }
start() {  # start NAME NAMESPACE CMD...: in the namespace, from $tmp, logging to $run/logs/NAME.log
  local name="$1" ns="$2"; shift 2
  (cd "$tmp" && exec ip netns exec "$ns" "$@") >"$run/logs/$name.log" 2>&1 </dev/null &
  pids+=("$!"); names+=("$name")
}
sets=(--set 'trainer { total_steps: 100000000 eval_interval_steps: 0 checkpoint_interval_steps: 0 }'
      --set 'distributed { num_actors: 2 weights_every_updates: 50 stats_period_s: 0.5 }')
cfg=(--config "$src/deploy/configs/td3_small.pbtxt" "${sets[@]}" --domain "$domain")

echo "namespaces $ns_a ($veth_a $ip_a) and $ns_b ($veth_b $ip_b), discovery server $ip_a:$port, domain $domain"
start discovery "$ns_a" env -u ROS_DISCOVERY_SERVER "$src/deploy/discovery_server.sh" "$port" "$ip_a"
sleep 0.5
server_child=$(ps -o pid= --ppid "${pids[0]}" | tr -d ' ' | head -1)
[[ -n "$server_child" ]] && pids+=("$server_child") && names+=(discovery_server)
kill -0 "${pids[0]}" 2>/dev/null || fail "the discovery server did not start: $(cat "$run/logs/discovery.log")"
a_env=(env "ROS_DISCOVERY_SERVER=$ip_a:$port")
b_env=(env -u ROS_DISCOVERY_SERVER)
start replay "$ns_a" "${a_env[@]}" "$bin/replay/skyforge_replay" "${cfg[@]}" --qos "$qos_a" --profile skyforge_lan --insecure
start learner "$ns_a" "${a_env[@]}" "$bin/learner/skyforge_learner" "${cfg[@]}" --qos "$qos_a" --profile skyforge_lan --insecure --run-dir "$run"
t0=$(now_ms)
start monitor "$ns_b" "${b_env[@]}" "$bin/monitor/skyforge_monitor" --domain "$domain" --qos "$qos_b" --profile skyforge_ds_client \
  --csv-dir "$run/monitor" --quiet
for a in 0 1; do
  start "actor_$a" "$ns_b" "${b_env[@]}" "$bin/actor/skyforge_actor" "${cfg[@]}" --qos "$qos_b" --profile skyforge_ds_client --insecure --actor-id "$a"
done

col() { head -1 "$1" | tr ',' '\n' | grep -n -x "$2" | cut -d: -f1; }
max_of() { awk -F, -v c="$(col "$1" "$2")" 'NR > 1 && $c + 0 > m { m = $c + 0 } END { print m + 0 }' "$1"; }
seen_at() {  # seen_at NAME: monitor time (s) at which participant NAME was discovered, or empty
  awk -F, -v n="$1" '$3 == n && $4 == "discovered" { print $1; exit }' "$run/monitor/participants.csv" 2>/dev/null
}
trained() {
  local a="$run/monitor/actors.csv" r="$run/monitor/replay.csv" l="$run/monitor/learner.csv"
  [[ -s "$a" && -s "$r" && -s "$l" ]] || return 1
  [[ $(max_of "$r" inserted) -gt 10000 && $(max_of "$l" updates) -gt 500 ]] || return 1
  awk -F, -v ci="$(col "$a" actor_id)" -v cv="$(col "$a" policy_version)" \
    'NR > 1 && $cv > 0 { ok[$ci] = 1 } END { exit !(length(ok) >= 2) }' "$a"
}
first_insert_ms=""
for (( i = 0; i < 300; i++ )); do
  note_shm
  for k in "${!pids[@]}"; do kill -0 "${pids[$k]}" 2>/dev/null || fail "${names[$k]} exited early"; done
  if [[ -z "$first_insert_ms" && -s "$run/monitor/replay.csv" && $(max_of "$run/monitor/replay.csv" inserted) -gt 0 ]]; then
    first_insert_ms=$(( $(now_ms) - t0 ))
  fi
  trained && break
  sleep 0.2
done
trained || fail "within 60 s: the replay did not store 10000 transitions, the learner did not pass 500 updates, or an actor never got weights > 0"
t_trained=$(( $(now_ms) - t0 ))
# Measure the steady rate for a while.
sleep 8
note_shm
rx_bytes=$(ip netns exec "$ns_a" cat "/sys/class/net/$veth_a/statistics/rx_bytes")
tx_bytes=$(ip netns exec "$ns_a" cat "/sys/class/net/$veth_a/statistics/tx_bytes")

# Stop: actors and monitor first, then learner, replay, discovery server; each by its PID.
stop() {  # stop NAME EXPECTED_STATUS
  local k
  for k in "${!names[@]}"; do [[ "${names[$k]}" == "$1" ]] && break; done
  kill -TERM "${pids[$k]}" 2>/dev/null
  local deadline=$(( SECONDS + 20 ))
  while kill -0 "${pids[$k]}" 2>/dev/null && [[ $SECONDS -lt $deadline ]]; do sleep 0.1; done
  kill -0 "${pids[$k]}" 2>/dev/null && fail "$1 did not stop on SIGTERM"
  wait "${pids[$k]}"; local rc=$?
  [[ $rc -eq $2 ]] || fail "$1 exited with status $rc, expected $2"
}
stop actor_0 0; stop actor_1 0; stop monitor 0; stop learner 130; stop replay 0; stop discovery 0
left_shm=""
for f in $(printf '%s\n' "${shm_files[@]}" | sort -u); do [[ -e "$f" ]] && left_shm+="$f "; done
[[ -z "$left_shm" ]] || fail "after a clean stop, shared-memory files of these processes are left (removed on exit): $left_shm"

r="$run/monitor/replay.csv" l="$run/monitor/learner.csv" a="$run/monitor/actors.csv"
inserted=$(max_of "$r" inserted); rejected=$(max_of "$r" rejected); updates=$(max_of "$l" updates)
[[ $rejected -eq 0 ]] || fail "the replay rejected $rejected messages"
# Every stored transition is 124 B of payload (obs 13, action 3, reward, next obs 13, done):
# at least that much must have entered A through its veth.
min_bytes=$(( inserted * 124 ))
[[ $rx_bytes -ge $min_bytes ]] || fail "only $rx_bytes bytes entered $ns_a over the veth for $inserted transitions (>= $min_bytes expected): not over the link"
for p in skyforge_replay skyforge_learner skyforge_actor_0 skyforge_actor_1; do
  [[ -n "$(seen_at "$p")" ]] || fail "the monitor in $ns_b never discovered $p"
done
grep -q "replay server stopping" "$run/logs/replay.log" || fail "replay did not stop cleanly"
grep -q "actor 0 stopping" "$run/logs/actor_0.log" && grep -q "actor 1 stopping" "$run/logs/actor_1.log" ||
  fail "the actors did not stop cleanly"
versions=$(awk -F, -v ci="$(col "$a" actor_id)" -v cv="$(col "$a" policy_version)" \
  'NR > 1 && $cv > m[$ci] { m[$ci] = $cv } END { for (i in m) printf "actor %s v%s ", i, m[i] }' "$a")
# Steady insert rate: mean of ReplayStats.insert_rate over the last 8 s (as seen from B).
rate=$(awk -F, -v ct=1 -v c="$(col "$r" insert_rate)" 'NR > 1 { t[NR] = $ct; v[NR] = $c; last = $ct }
  END { for (i in t) if (t[i] >= last - 8) { s += v[i]; k++ } printf "%.0f", k ? s / k : 0 }' "$r")
ups=$(awk -F, -v c="$(col "$l" updates_per_second)" 'NR > 1 { v[NR] = $c; n = NR }
  END { for (i = n - 10; i <= n; i++) if (i > 1) { s += v[i]; k++ } printf "%.0f", k ? s / k : 0 }' "$l")
echo "discovery (monitor in $ns_b, from its start): replay $(seen_at skyforge_replay) s, learner $(seen_at skyforge_learner) s," \
     "actors $(seen_at skyforge_actor_0) / $(seen_at skyforge_actor_1) s; first transitions stored in $ns_a ${first_insert_ms:-?} ms" \
     "after the actors started; trained (10000 stored, 500 updates, weights > 0 at both actors) after $t_trained ms"
echo "across the veth: $inserted transitions stored, $rate transitions/s (last 8 s), learner $ups updates/s, $updates updates;" \
     "veth into $ns_a: $rx_bytes B (>= $min_bytes B of transitions), out: $tx_bytes B; $versions"
echo "PASS"
