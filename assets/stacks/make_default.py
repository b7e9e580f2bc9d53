#!/usr/bin/env python3
"""Writes assets/stacks/default.ron: `botlab config --plain` (the default stack as RON)
with each field's doc comment from the source above it, so that `botlab config` prints a
complete, commented default that loads back unchanged (a unit test in src/config.rs
checks both). Run from the repository root after changing a default or a field:

    cargo build --release && python3 assets/stacks/make_default.py
"""
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

def struct_docs():
    """{struct name: {field: (doc lines, type)}} for every `pub struct` in src/."""
    out = {}
    for f in (ROOT / "src").rglob("*.rs"):
        text = f.read_text()
        for m in re.finditer(r"pub struct (\w+)\s*\{(.*?)\n\}", text, re.S):
            fields, doc = {}, []
            for line in m.group(2).split("\n"):
                s = line.strip()
                if s.startswith("///"):
                    doc.append(s[3:].strip())
                elif s.startswith("pub "):
                    fm = re.match(r"pub (\w+): ([^,]+),?", s)
                    if fm:
                        fields[fm.group(1)] = (doc, fm.group(2))
                    doc = []
                elif not s.startswith("#["):
                    doc = []
            out.setdefault(m.group(1), fields)
    return out

def main():
    docs = struct_docs()
    plain = subprocess.run([str(ROOT / "target/release/botlab"), "config", "--plain"],
                           check=True, capture_output=True, text=True).stdout
    lines = ["// The default stack: the `stack:` part of a scenario, or a `--stack` file.",
             "// Printed by `botlab config`; every field is optional (a field left out",
             "// takes the default shown). Units are in the names: _m metres, _rad radians,",
             "// _s seconds, _mps and _radps speeds.", ""]
    stack = ["StackConfig"]
    for line in plain.rstrip("\n").split("\n"):
        indent = line[: len(line) - len(line.lstrip())]
        m = re.match(r"\s*(\w+): (.*)$", line)
        if m:
            name, rest = m.groups()
            owner = docs.get(stack[-1], {}) if stack[-1] else {}
            doc, ty = owner.get(name, ([], None))
            for d in doc:
                lines.append(f"{indent}// {d}")
            if rest.endswith("("):
                inner = re.sub(r"Option<(.*)>", r"\1", ty or "").strip()
                stack.append(inner if inner in docs else None)
            elif rest.endswith("(("):
                stack.append(None)  # an enum variant's fields: no struct to read
        elif line.strip().startswith(")"):
            if len(stack) > 1:
                stack.pop()
        lines.append(line)
    (ROOT / "assets/stacks/default.ron").write_text("\n".join(lines) + "\n")

if __name__ == "__main__":
    main()
