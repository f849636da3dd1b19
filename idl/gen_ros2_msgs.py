#!/usr/bin/env python3
"""Generates the ROS 2 message package skyforge_msgs from idl/skyforge.idl (the build runs it;
nothing is written twice by hand): one .msg per struct, the IDL's constants in each, its
comments kept, plus package.xml and an ament CMakeLists.txt, so a ROS 2 workspace builds it
with colcon and `ros2 topic echo /skyforge/<topic>` can decode the mirrors that --ros2 writes.

For these final, flat types Fast DDS's CDR is ROS 2's CDR field for field, so the mirrors carry
the same bytes; a key (@key) has no ROS 2 counterpart and is left out of the type (the mirror
types are unkeyed). The IDL is read by idl_subset.py, which refuses what it cannot translate.
  gen_ros2_msgs.py IDL OUT_DIR [VERSION]"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from idl_subset import parse  # noqa: E402  (the IDL subset parser both generators share)


def msg_text(name, doc, fields, consts):
    out = [f"# skyforge_msgs/{name}: generated from idl/skyforge.idl by idl/gen_ros2_msgs.py; do not edit."]
    out += [f"# {d}".rstrip() for d in doc]
    for ros, cname, value, comment in consts:
        out.append(f"{ros} {cname}={value}" + (f"  # {comment}" if comment else ""))
    for ros, field, above, trailing, key in fields:
        out += [f"# {d}".rstrip() for d in above]
        note = " ".join(x for x in [trailing, "(a DDS key in Skyforge's own type)" if key else ""] if x)
        out.append(f"{ros} {field}" + (f"  # {note}" if note else ""))
    return "\n".join(out) + "\n"


PACKAGE_XML = """<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>skyforge_msgs</name>
  <version>{version}</version>
  <description>Skyforge's DDS message types as ROS 2 messages (generated from idl/skyforge.idl), for
    the rt/skyforge/* mirrors that Skyforge processes write with --ros2.</description>
  <maintainer email="skyforge@example.invalid">Skyforge</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
"""

CMAKE = """# skyforge_msgs: generated from idl/skyforge.idl by idl/gen_ros2_msgs.py; do not edit.
cmake_minimum_required(VERSION 3.8)
project(skyforge_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
rosidl_generate_interfaces(${{PROJECT_NAME}}
{files}
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
"""


def main(idl, out, version="0.0.0"):
    structs, consts = parse(idl)
    os.makedirs(os.path.join(out, "msg"), exist_ok=True)
    for name, doc, fields in structs:
        with open(os.path.join(out, "msg", f"{name}.msg"), "w", encoding="utf-8") as f:
            f.write(msg_text(name, doc, fields, consts))
    with open(os.path.join(out, "package.xml"), "w", encoding="utf-8") as f:
        f.write(PACKAGE_XML.format(version=version))
    with open(os.path.join(out, "CMakeLists.txt"), "w", encoding="utf-8") as f:
        f.write(CMAKE.format(files="\n".join(f'  "msg/{name}.msg"' for name, _, _ in structs)))


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    main(*sys.argv[1:])
