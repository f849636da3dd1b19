"""The subset of OMG IDL that idl/skyforge.idl uses, parsed for the build's generators
(gen_ros2_msgs.py: the ROS 2 messages; gen_fields.py: the field tables of every type): modules,
structs, module-level constants, fields of the primitive types below, sequence<T>, string, and
// comments (kept as documentation). Anything else is an error naming the line, so a new IDL
construct cannot be mistranslated silently."""
import re
import sys

# IDL type -> ROS 2 type (the same CDR encoding).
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
    sys.exit(f"idl_subset: {path}:{n}: {msg}")


def parse(path):
    """[(struct name, doc lines, [fields]), ...] and [constants]. A field is (ROS 2 type, name,
    comment lines above it, trailing comment, keyed); a constant (ROS 2 type, name, value,
    comment)."""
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


