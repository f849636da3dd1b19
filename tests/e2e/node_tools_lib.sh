# The ecosystem's reference readers from npm (deploy/install_node_tools.sh), for the tests that
# check Skyforge's MCAP files, its Foxglove server and its ROS 2 names (sourced):
#   find_node_tools    sets node_tools to their folder ($SKYFORGE_NODE_TOOLS_DIR, else
#                      ${XDG_CACHE_HOME:-~/.cache}/skyforge/node-tools) when node and every
#                      package are there, else to "" (the test then skips those checks)
find_node_tools() {
  local dir="${SKYFORGE_NODE_TOOLS_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/skyforge/node-tools}" p
  node_tools=""
  command -v node >/dev/null || return 0
  for p in @mcap/core @foxglove/omgidl-parser @foxglove/omgidl-serialization @foxglove/ws-protocol ws @foxglove/ros2; do
    [[ -f "$dir/node_modules/$p/package.json" ]] || return 0
  done
  node_tools="$dir"
}
