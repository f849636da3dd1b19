#!/usr/bin/env python3
"""Generates skyforge/idl/skyforge_fields.h from idl/skyforge.idl (the build runs it): for each
message type, `for_each_field(sample, f)` calls f(name, value) for every field in the IDL's
order, with the IDL's field names. The one field table of every type, used by --echo's JSON,
the monitor's CSVs and the dashboard (monitor/), so none of them transcribes the IDL by hand.
  gen_fields.py IDL OUT_HEADER"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from idl_subset import parse  # noqa: E402


def main(idl, out):
    structs, _ = parse(idl)
    lines = [
        "// Generated from idl/skyforge.idl by idl/gen_fields.py; do not edit.",
        "// for_each_field(sample, f): f(name, value) for every field of a message type, in the IDL's order.",
        "#pragma once",
        "",
        '#include "skyforge/idl/skyforge.h"',
        "",
        "namespace skyforge::msg {",
    ]
    for name, _, fields in structs:
        lines += ["", "template <class F>", f"void for_each_field(const {name}& s, F&& f) {{"]
        lines += [f'  f("{field}", s.{field}());' for _, field, _, _, _ in fields]
        lines.append("}")
    lines += ["", "}  // namespace skyforge::msg", ""]
    os.makedirs(os.path.dirname(out), exist_ok=True)
    text = "\n".join(lines)
    if not os.path.exists(out) or open(out, encoding="utf-8").read() != text:
        with open(out, "w", encoding="utf-8") as f:
            f.write(text)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(*sys.argv[1:])
