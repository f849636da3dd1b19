#!/usr/bin/env bash
# Installs the robotics ecosystem's own reference readers from npm into a cache folder outside
# the repository, where the tests that check Skyforge's MCAP files (dds_mcap_record), its
# Foxglove WebSocket server and its ROS 2 names find them; without them those checks skip (77).
#   @mcap/core                      MCAP's reference reader (indexed and CRC-checking stream)
#   @foxglove/omgidl-parser         OMG IDL parser (the schemas MCAP files carry)
#   @foxglove/omgidl-serialization  CDR decoder driven by those schemas
#   @foxglove/ws-protocol, ws       the Foxglove WebSocket protocol's client, on Node's ws
#   @foxglove/ros2                  a ROS 2 participant in TypeScript (on @foxglove/rtps)
# Needs node and npm (the npm registry only). Usage: install_node_tools.sh [DIR]
#   DIR defaults to $SKYFORGE_NODE_TOOLS_DIR, else ${XDG_CACHE_HOME:-~/.cache}/skyforge/node-tools
#   (tests/e2e/node_tools_lib.sh looks in the same places). About 10 MB, a few seconds.
set -euo pipefail
dir="${1:-${SKYFORGE_NODE_TOOLS_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/skyforge/node-tools}}"
packages=(@mcap/core@2.2.2 @foxglove/omgidl-parser@1.1.0 @foxglove/omgidl-serialization@1.0.3
          @foxglove/ws-protocol@0.8.0 ws@8.23.4 @foxglove/ros2@1.0.8
          avl@1.5.3)  # @foxglove/rtps needs avl <1.6 (1.6.0 dropped the CommonJS default export it uses)

command -v node >/dev/null || { echo "install_node_tools: node not found" >&2; exit 1; }
command -v npm >/dev/null || { echo "install_node_tools: npm not found" >&2; exit 1; }

check() {
  local p
  for p in "${packages[@]}"; do
    local name="${p%@*}" version="${p##*@}"
    [ "$(node -p "require(process.argv[1] + '/node_modules/$name/package.json').version" "$dir" 2>/dev/null)" = "$version" ] || return 1
  done
}
if check; then
  echo "install_node_tools: ${#packages[@]} packages present in $dir"
  exit 0
fi
mkdir -p "$dir"
echo "install_node_tools: installing ${packages[*]} into $dir"
npm install --prefix "$dir" --no-audit --no-fund --loglevel=error "${packages[@]}"
check || { echo "install_node_tools: installed, but the versions do not match" >&2; exit 1; }
echo "install_node_tools: ok ($(du -sh "$dir" | cut -f1) in $dir)"
