#!/usr/bin/env bash
# Installs the Debian 12 packages Skyforge builds and runs with, only those that are missing.
# Run as root (or with sudo available). Safe to run repeatedly.
# With --test-tools (deploy/test.sh) also what only tests use: Chromium and curl (the dashboard's
# browser test, dds_dashboard, skipped without them), slic3r and prusa-slicer (sim_toolpath_slicer
# slices generated parts with them, skipped without both), Node.js and npm when missing, and ONNX Runtime for Node.js
# (deploy/install_onnxruntime_node.sh, about 300 MB from the npm registry into ~/.cache/skyforge
# of the user running this) for the export_onnx test's runtime check; best effort: without it
# that check is skipped. SKYFORGE_ONNXRUNTIME_NODE=0 leaves it out. Also the robotics
# ecosystem's reference readers from npm (deploy/install_node_tools.sh: @mcap/core, Foxglove's
# IDL/CDR and WebSocket packages, @foxglove/ros2), best effort; SKYFORGE_NODE_TOOLS=0 leaves them out.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libprotobuf-dev protobuf-compiler libspdlog-dev libfmt-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libfastrtps-dev fastddsgen fastdds-tools libssl-dev iproute2
  python3 python3-matplotlib python3-numpy python3-scipy
  libonnx-dev python3-onnx
  libcpp-httplib-dev  # skyforge_monitor --http (the dashboard)
  zlib1g-dev  # CRC-32 of MCAP recordings
  libboost-dev  # Boost.Beast: skyforge_monitor --foxglove (the Foxglove WebSocket server)
)
TEST_PACKAGES=(chromium curl slic3r prusa-slicer python3-rosidl)  # python3-rosidl: dds_ros2 checks skyforge_msgs with ROS 2's parser

install_packages() {
  local missing=() p
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    echo "install_deps: all ${#PACKAGES[@]} packages present"
    return 0
  fi

  local SUDO=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "install_deps: need root to install: ${missing[*]}" >&2; exit 1; }
    SUDO=sudo
  fi
  echo "install_deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
}

test_tools=0
[ "${1:-}" = "--test-tools" ] && test_tools=1 && PACKAGES+=("${TEST_PACKAGES[@]}")
install_packages
# Node.js and npm from Debian where there are none (a fresh machine), best effort: Debian's npm
# brings a few hundred small packages, and only the checks below need it.
want_node=0
[ "${SKYFORGE_ONNXRUNTIME_NODE:-1}" != 0 ] || [ "${SKYFORGE_NODE_TOOLS:-1}" != 0 ] && want_node=1
if [ $test_tools -eq 1 ] && [ $want_node -eq 1 ] && ! { command -v npm >/dev/null && command -v node >/dev/null; }; then
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO=sudo
  echo "install_deps: installing nodejs npm (for onnxruntime-node and the ecosystem's reference readers)"
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends nodejs npm ||
    echo "install_deps: warning: nodejs/npm not installed; the checks that need them skip" >&2
fi
if [ $test_tools -eq 1 ] && [ "${SKYFORGE_ONNXRUNTIME_NODE:-1}" != 0 ] && command -v npm >/dev/null && command -v node >/dev/null; then
  timeout 600 "$here/install_onnxruntime_node.sh" ||
    echo "install_deps: warning: onnxruntime-node not installed; export_onnx skips its ONNX Runtime check" >&2
fi
# The MCAP, Foxglove and ROS 2 reference readers (deploy/install_node_tools.sh, about 10 MB from
# npm into ~/.cache/skyforge/node-tools); without them dds_topic_tools skips its reference-reader
# checks. SKYFORGE_NODE_TOOLS=0 leaves them out.
if [ $test_tools -eq 1 ] && [ "${SKYFORGE_NODE_TOOLS:-1}" != 0 ] && command -v npm >/dev/null && command -v node >/dev/null; then
  timeout 300 "$here/install_node_tools.sh" ||
    echo "install_deps: warning: the npm reference readers are not installed; their checks skip" >&2
fi
