#!/usr/bin/env python3
"""Generates the ROS 2 message package skyforge_msgs from idl/skyforge.idl (the build runs it;
nothing is written twice by hand): one .msg per struct, the IDL's constants in each, its
comments kept, plus package.xml and an ament CMakeLists.txt, so a ROS 2 workspace builds it
with colcon and `ros2 topic echo /skyforge/<topic>` can decode the mirrors that --ros2 writes.

For these final, flat types Fast DDS's CDR is ROS 2's CDR field for field, so the mirrors carry
the same bytes; a key (@key) has no ROS 2 counterpart and is left out of the type (the mirror
types are unkeyed). The subset of IDL parsed is what skyforge.idl uses: modules, structs,
constants, fields of the types below, sequence<T>, string, // comments; anything else is an
error naming the line, so a new IDL construct cannot be mistranslated silently.
  gen_ros2_msgs.py IDL OUT_DIR [VERSION]"""
import os
import re
import sys

TYPES = {
    "boolean": "bool", "octet": "uint8", "char": "char",
    "short": "int16", "unsigned short": "uint16",
    "long": "int32", "unsigned long": "uint32",
    "long long": "int64", "unsigned long long": "uint64",
    "float": "float32", "double": "float64", "string": "string",
}
TYPE_RE = "|".join(sorted((re.escape(t) for t in TYPES), key=len, reverse=True))
FIELD = re.compile(rf"^(@key\s+)?(sequence<\s*({TYPE_RE})\s*>|{TYPE_RE})\s+([a-z][a-z0-9_]*)\s*;\s*(//\s?(.*))?$")
CONST = re.compile(rf"^const\s+({TYPE_RE})\s+([A-Z][A-Z0-9_]*)\s*=\s*([^;]+);\s*(//\s?(.*))?$")


def fail(path, n, msg):
    sys.exit(f"gen_ros2_msgs: {path}:{n}: {msg}")


def parse(path):
    """[(struct name, [fields]), ...] and [constants]; a field is (ros type, name, comment lines,
    trailing comment); comments above a field or struct are kept."""
    structs, consts, pending = [], [], []
    current = None
    for n, raw in enumerate(open(path, encoding="utf-8"), 1):
        line = raw.strip()
        if not line:
            pending = [] if current is None else pending
            continue
        if line.startswith("//"):
            pending.append(line[2:].strip())
            continue
        if re.match(r"^module\s+\w+\s*\{$", line) or line == "};" and current is None:
            pending = []
            continue
        m = re.match(r"^struct\s+([A-Z][A-Za-z0-9]*)\s*\{$", line)
        if m:
            current = (m.group(1), pending, [])
            pending = []
            continue
        if line == "};":
            structs.append(current)
            current = None
            continue
        m = CONST.match(line)
        if m and current is None:
            consts.append((TYPES[m.group(1)], m.group(2), m.group(3).strip(), m.group(5) or ""))
            pending = []
            continue
        m = FIELD.match(line)
        if m and current is not None:
            base = m.group(3) or m.group(2)
            ros = TYPES[base] + ("[]" if m.group(3) else "")
            current[2].append((ros, m.group(4), pending, m.group(6) or "", bool(m.group(1))))
            pending = []
            continue
        fail(path, n, f"not in the IDL subset this generator translates: {line}")
    if current is not None:
        fail(path, n, f"struct {current[0]} is not closed")
    return structs, consts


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
