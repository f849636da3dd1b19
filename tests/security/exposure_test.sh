#!/usr/bin/env bash
# security_plain_exposure: a process in plain mode on a participant profile that reaches other
# hosts (skyforge_lan, skyforge_ds_client) refuses to start (exit 2, naming --security and
# --insecure) unless given --insecure (or SKYFORGE_INSECURE=1); on the loopback profiles it
# starts as before. Each start that is allowed runs for a moment on its own domain (--duration).
#   exposure_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1" src="$2"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
domain=$(( 20 + ($$ + 83) % 200 ))
qos="$src/deploy/qos/skyforge_qos.xml"
fail() { echo "FAIL: $*"; exit 1; }
replay() { "$bin/replay/skyforge_replay" --domain "$domain" --qos "$qos" --duration 0.3 "$@" > "$tmp/out" 2>&1; }
for p in skyforge_lan skyforge_ds_client; do
  replay --profile "$p"; rc=$?
  [[ $rc -eq 2 ]] || fail "$p without --security or --insecure: exit $rc, expected 2: $(cat "$tmp/out")"
  grep -q -- "--security DIR" "$tmp/out" && grep -q -- "--insecure" "$tmp/out" || fail "$p: the message does not say what to do: $(cat "$tmp/out")"
  "$bin/actor/skyforge_actor" --domain "$domain" --qos "$qos" --profile "$p" --duration 0.3 > "$tmp/out" 2>&1; rc=$?
  [[ $rc -eq 2 ]] || fail "actor on $p: exit $rc, expected 2"
  "$bin/learner/skyforge_learner" --domain "$domain" --qos "$qos" --profile "$p" --run-dir "$tmp/run" > "$tmp/out" 2>&1; rc=$?
  [[ $rc -eq 2 ]] || fail "learner on $p: exit $rc, expected 2"
  echo "$p, plain: refused (exit 2): $(head -c 160 "$tmp/out")..."
done
replay --profile skyforge_lan --insecure; rc=$?
[[ $rc -eq 0 ]] || fail "skyforge_lan --insecure: exit $rc: $(cat "$tmp/out")"
SKYFORGE_INSECURE=1 replay --profile skyforge_lan; rc=$?
[[ $rc -eq 0 ]] || fail "skyforge_lan with SKYFORGE_INSECURE=1: exit $rc: $(cat "$tmp/out")"
for p in skyforge_local skyforge_local_shm skyforge_udp_only; do
  replay --profile "$p"; rc=$?
  [[ $rc -eq 0 ]] || fail "$p (loopback) in plain mode: exit $rc: $(cat "$tmp/out")"
done
echo "allowed: skyforge_lan with --insecure or SKYFORGE_INSECURE=1; skyforge_local, skyforge_local_shm and skyforge_udp_only in plain mode"
echo PASS
