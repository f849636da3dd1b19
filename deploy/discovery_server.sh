#!/usr/bin/env bash
# Runs the Fast DDS discovery server for a multi-host Skyforge run (docs/DEPLOY.md).
#
#   deploy/discovery_server.sh [PORT] [LISTEN_IP]      defaults: 11811, 0.0.0.0 (all interfaces)
#
# Server id is fixed at 0, so its GUID prefix is 44.53.00.5f.45.50.52.4f.53.49.4d.41: the prefix
# that the skyforge_ds_client profile expects and that ROS_DISCOVERY_SERVER=IP:PORT (one entry)
# maps to. Runs in the foreground until SIGINT/SIGTERM.
#
# SKYFORGE_DISCOVERY_BACKUP_DIR=DIR: run as a BACKUP server (-b) that keeps its discovery state in
# DIR, so a restarted server still knows the participants that were already running. Without it,
# participants created before a server restart did not discover ones created after it (measured,
# docs/DEPLOY.md).
set -euo pipefail

port="${1:-11811}"
listen="${2:-0.0.0.0}"

if ! [[ "$port" =~ ^[0-9]+$ ]] || (( port < 1 || port > 65535 )); then
  echo "discovery_server.sh: PORT must be 1..65535, got '$port'" >&2
  echo "usage: $0 [PORT] [LISTEN_IP]" >&2
  exit 2
fi

args=(-i 0 -l "$listen" -p "$port")
if [[ -n "${SKYFORGE_DISCOVERY_BACKUP_DIR:-}" ]]; then
  mkdir -p "$SKYFORGE_DISCOVERY_BACKUP_DIR"
  cd "$SKYFORGE_DISCOVERY_BACKUP_DIR"  # the server writes its backup files to the working directory
  args+=(-b)
fi

# `fastdds discovery` is a Python wrapper around fast-discovery-server; when the wrapper gets
# SIGTERM it exits and leaves the server running (measured). Run the server itself where it
# exists, otherwise the wrapper.
if command -v fast-discovery-server >/dev/null 2>&1; then
  cmd=(fast-discovery-server "${args[@]}")
elif command -v fastdds >/dev/null 2>&1; then
  cmd=(fastdds discovery "${args[@]}")
else
  echo "discovery_server.sh: Fast DDS discovery server not found (neither 'fast-discovery-server' nor 'fastdds' is on PATH)." >&2
  echo "  Install it on Debian 12 with:  apt-get install fastdds-tools" >&2
  exit 127
fi

# The server shuts down cleanly on SIGINT but dies on SIGTERM, leaving its shared-memory files in
# /dev/shm (measured). Turn SIGTERM (systemd, kill) into SIGINT for the server.
"${cmd[@]}" &
child=$!
trap 'kill -INT "$child" 2>/dev/null' INT TERM
rc=0
wait "$child" || rc=$?
while kill -0 "$child" 2>/dev/null; do  # wait was interrupted by a trapped signal
  rc=0
  wait "$child" || rc=$?
done
exit "$rc"
