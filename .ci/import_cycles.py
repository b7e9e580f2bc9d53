#!/usr/bin/env python3
"""Find import circles among the library's source files, from the code itself.

Usage: import_cycles.py [CRATE_ROOT] [--no-tests] [--allow-folder-cycles] [--dot FILE]
       import_cycles.py --self-test

Nodes are the files of `src/**/*.rs` as modules (`lib.rs` is the root, `a.rs` and
`a/mod.rs` are `a`, `a/b.rs` is `a::b`); `main.rs`, `src/bin/` and modules only main.rs
declares are the binary's (it imports the library as `botlab::`) and are skipped.
An edge A -> B means code in A names a path into B, which is what ties A to B:
  * every `use` path, `pub use` re-exports too, braces expanded, nested ones included
    (`use crate::a::{b::C, d::{E, F}}`; `{self, ..}` is the prefix itself);
  * every path in code starting with `crate::`, `super::`, `self::` (not `$crate::`),
    `super`/`self` relative to the enclosing module, inline ones included (the
    `use super::*;` of a file's `mod tests` is the file itself: a dropped self-edge);
  * a path whose first segment names a child module of the file counts as `self::`
    (`pub use motion_model::Foo;` in `localization/mod.rs`).
A path resolves to its deepest prefix that is a module file: `crate::a::b::C` to
`a/b.rs` (or `a/b/mod.rs`) if it exists, else `a.rs`/`a/mod.rs`; so a re-exported name
leads to the re-exporting mod.rs, and from there on.  `mod x;` declarations are not
edges (a parent owns its children without using them); comments, strings and chars are
skipped by a small tokenizer.  Test code counts (it must compile with the rest), but
--no-tests drops edges made in `#[cfg(test)] mod x {..}` blocks and in files declared
`#[cfg(test)] mod x;`.
Circles are strongly connected components (iterative Tarjan).  Two files of one folder
(a parent and its helper) are tolerated; a larger circle or one spanning folders fails,
and so does a cycle of folders (`src/a/b/c.rs` is in `a/b`, top-level files in `src`)
unless --allow-folder-cycles.  Exit status: 0 OK, 1 circles found, 2 usage error.
"""
import argparse, contextlib, io, os, re, sys, tempfile
from collections import defaultdict
from pathlib import Path

TOKEN = re.compile(r'''
    (?P<nl>\n) | (?P<ws>[ \t\r\f\v]+) | (?P<comment>//[^\n]*) | (?P<block>/\*)
  | (?P<raw>[bc]?r(?P<h>\#*)".*?"(?P=h)) | (?P<str>[bc]?"(?:\\.|[^"\\])*")
  | (?P<chr>b?'(?:\\.[^'\\]*|[^\\'])') | (?P<life>'[A-Za-z_]\w*)
  | (?P<id>(?:r\#)?[A-Za-z_]\w*) | (?P<p>::|.)''', re.X | re.S)
CFG_TEST = ["#", "[", "cfg", "(", "test", ")", "]"]


def tokenize(text):
    """[(kind, text, line)] of identifiers ('id') and punctuation ('p'), the rest dropped."""
    toks, i, line = [], 0, 1
    while i < len(text):
        m = TOKEN.match(text, i)
        kind, s = m.lastgroup, m.group()
        if kind == "block":  # block comments nest in Rust
            depth, j = 1, i + 2
            while depth and j < len(text):
                step = {"/*": 1, "*/": -1}.get(text[j:j + 2], 0)
                depth, j = depth + step, j + (2 if step else 1)
            s = text[i:j]
        elif kind in ("id", "p"):
            toks.append((kind, s.removeprefix("r#"), line))
        line, i = line + s.count("\n"), i + len(s)
    return toks + [("eof", "", line)] * 8


def parse_use(toks, i, prefix, out):
    """Expand the use tree at toks[i]; append (segments, line) to out; return next index."""
    segs = list(prefix)
    while toks[i][0] != "eof":
        kind, v, line = toks[i]
        if v == "{":
            i += 1
            while toks[i][1] not in ("}", ";", ""):
                j = parse_use(toks, i, segs, out)
                i = j + (toks[j][1] == ",") if j > i else i + 1
            return i + 1
        if v == "*":
            out.append((segs + ["*"], line))
            return i + 1
        if v == "::":
            i += 1
            continue
        if kind != "id":
            return i
        if not (v == "self" and prefix and segs == prefix):  # `{self, ..}`: the prefix
            segs.append(v)
        i += 1
        if toks[i][1] != "::":
            out.append((segs, line))
            return i + 2 if toks[i][1] == "as" else i


def module_after(toks, i):
    """Past attributes and `pub(..)` from toks[i]: (name, '{' or ';') if a `mod` follows."""
    while toks[i][1] in ("#", "pub", "("):  # `(` only after `pub`
        close = {"#": "]", "(": ")"}.get(toks[i][1])
        while close and toks[i][1] not in (close, ""):
            i += 1
        i += 1
    if toks[i][1] == "mod" and toks[i + 1][0] == "id" and toks[i + 2][1] in ("{", ";"):
        return toks[i + 1][1], toks[i + 2][1]


def scan_file(toks, filemod, resolve, test_children):
    """Yield (line, path text, target file or None, in_test) for the paths of a file."""
    stack, depth, pending, i = [], 0, None, 0  # stack: (name, depth, in_test)
    while toks[i][0] != "eof":
        kind, v, line = toks[i]
        cur, in_test = list(filemod) + [s[0] for s in stack], any(s[2] for s in stack)
        if [t[1] for t in toks[i:i + 7]] == CFG_TEST:
            name, end = module_after(toks, i + 7) or (None, None)
            pending = "test" if end == "{" else pending
            if end == ";":
                test_children.add(tuple(filemod) + (name,))
            i += 7
            continue
        if v == "mod" and toks[i + 1][0] == "id" and toks[i + 2][1] == "{":
            pending = (toks[i + 1][1], pending == "test")
        elif v == "{":
            depth += 1
            if isinstance(pending, tuple):
                stack.append((pending[0], depth, pending[1] or in_test))
                pending = None
        elif v == "}":
            if stack and stack[-1][1] == depth:
                stack.pop()
            depth -= 1
        elif kind == "id" and v == "use":
            found = []
            i = parse_use(toks, i + 1, [], found)
            for segs, ln in found:
                yield ln, "use " + "::".join(segs), resolve(segs, cur, filemod), in_test
            continue
        elif kind == "id" and toks[i + 1][1] == "::" and toks[i - 1][1] not in ("::", "$", "."):
            segs, j = [v], i + 1
            while toks[j][1] == "::" and toks[j + 1][0] == "id":
                segs, j = segs + [toks[j + 1][1]], j + 2
            target = resolve(segs, cur, filemod)
            if target is not None:
                yield line, "::".join(segs), target, in_test
            i = j
            continue
        i += 1


def load_crate(root):
    """{module tuple: file} for the library's files (binary-only ones left out)."""
    src = root / "src"
    decl = lambda f: set(re.findall(r"^\s*(?:pub(?:\([^)]*\))?\s+)?mod\s+(\w+)\s*;",
                                    f.read_text(encoding="utf-8"), re.M)) if f.exists() else set()
    bin_only = decl(src / "main.rs") - decl(src / "lib.rs")
    modules = {}
    for f in sorted(src.rglob("*.rs")):
        parts = f.relative_to(src).with_suffix("").parts
        if parts == ("main",) or parts[0] == "bin" or parts[0] in bin_only:
            continue
        mod = () if parts == ("lib",) else parts[:-1] if parts[-1] == "mod" else parts
        modules[mod] = f.relative_to(root).as_posix()
    return modules


def analyze(root, no_tests=False):
    """(files, edges) with edges {(from, to): [(line, text, in_test)]}."""
    modules = load_crate(root)

    def resolve(segs, cur, filemod):
        if segs[0] == "crate":
            full = segs[1:]
        elif segs[0] in ("super", "self"):
            full, k = list(cur), 0
            while segs[k:k + 1] in (["super"], ["self"]):
                if segs[k] == "super":
                    if not full:
                        return None
                    full.pop()
                k += 1
            full += segs[k:]
        elif tuple(filemod) + (segs[0],) in modules:  # a child module: `self::`
            full = list(filemod) + segs
        else:
            return None
        full = [s for s in full if s != "*"]
        for n in range(len(full), -1, -1):
            if tuple(full[:n]) in modules:
                return modules[tuple(full[:n])]

    edges, test_children, scanned = defaultdict(list), set(), {}
    for mod, f in modules.items():
        toks = tokenize((root / f).read_text(encoding="utf-8"))
        scanned[f] = list(scan_file(toks, mod, resolve, test_children))
    test_files = {f for mod, f in modules.items()
                  if any(mod[:len(t)] == t for t in test_children)}
    for f, found in scanned.items():
        for line, text, target, in_test in found:
            if target not in (None, f) and not (no_tests and (in_test or f in test_files)):
                edges[f, target].append((line, text, in_test or f in test_files))
    return sorted(modules.values()), dict(edges)


def sccs(nodes, adj):
    """Strongly connected components (Tarjan's algorithm, with an explicit stack)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    for root in nodes:
        if root in index:
            continue
        index[root] = low[root] = len(index)
        stack.append(root), on.add(root)
        work = [(root, iter(sorted(adj[root])))]
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w), on.add(w)
                    work.append((w, iter(sorted(adj[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = [stack.pop()]
                    while comp[-1] != v:
                        comp.append(stack.pop())
                    on.difference_update(comp)
                    out.append(sorted(comp))
    return sorted((c for c in out if len(c) > 1), key=lambda c: (-len(c), c))


def folder(f):  # src/a/b/c.rs -> a/b, src/x.rs -> src
    return "src" if (p := Path(f).relative_to("src").parent.as_posix()) == "." else p


def plural(n, word):
    return f"{n} {word}{'' if n == 1 else 's'}"


def describe(f, uses):
    """One `file:line  path` per source line; paths of one line merged as a brace tree."""
    by_line = defaultdict(list)
    for line, text, in_test in uses:
        if text.split("::") not in by_line[line, in_test]:
            by_line[line, in_test].append(text.split("::"))
    for (line, in_test), segs in sorted(by_line.items()):
        k = min(len(os.path.commonprefix(segs)), min(map(len, segs)) - 1) if len(segs) > 1 else 0
        text = "::".join(segs[0][:k] + ["{" + ", ".join("::".join(s[k:]) for s in segs) + "}"]) \
            if k else ", ".join("::".join(s) for s in segs)
        yield f"{f}:{line}  {text}{'  [test]' if in_test else ''}"


def report(root, no_tests=False, allow_folder_cycles=False, dot=None):
    files, edges = analyze(root, no_tests)
    adj, fadj, fedges = defaultdict(set), defaultdict(set), defaultdict(list)
    for a, b in sorted(edges):
        adj[a].add(b)
        if folder(a) != folder(b):
            fadj[folder(a)].add(folder(b))
            fedges[folder(a), folder(b)].append((a, b))
    circles, fcycles = sccs(files, adj), sccs(sorted({folder(f) for f in files}), fadj)
    across = [c for c in circles if len({folder(f) for f in c}) > 1]
    bad = [c for c in circles if len(c) > 2 or c in across]
    ok = not bad and (allow_folder_cycles or not fcycles)
    print(f"import cycles: {len(edges)} edges among {len(files)} files; "
          f"{plural(len(across), 'file circle')} across folders, largest circle "
          f"{plural(max(map(len, circles), default=1), 'file')}; "
          f"{plural(len(fcycles), 'folder cycle')}: {'OK' if ok else 'FAIL'}")
    for n, c in enumerate(circles, 1):
        spans = sorted({folder(f) for f in c})
        print(f"\nfile circle {n} ({'FAIL' if c in bad else 'tolerated'}): "
              f"{plural(len(c), 'file')} across {plural(len(spans), 'folder')} "
              f"({', '.join(spans)})\n  files: {' '.join(c)}")
        for (a, b), uses in sorted(edges.items()):
            if a in c and b in c:
                print(f"  {a} -> {b}\n      " + "\n      ".join(describe(a, uses)))
    for n, c in enumerate(fcycles, 1):
        print(f"\nfolder cycle {n}: {plural(len(c), 'folder')} ({', '.join(c)})")
        for (a, b), pairs in sorted(fedges.items()):
            if a in c and b in c:
                f, target = pairs[0]
                print(f"  {a} -> {b} ({plural(len(pairs), 'file edge')}), e.g. "
                      f"{next(describe(f, edges[f, target][:1]))}  -> {target}")
    if dot:
        red = {(a, b) for c in circles for a in c for b in c}
        with open(dot, "w", encoding="utf-8") as out:
            out.write("digraph imports {\n  rankdir=LR;\n  node [shape=box, fontsize=10];\n")
            out.writelines(f'  "{f}";\n' for f in files)
            out.writelines(f'  "{a}" -> "{b}"{" [color=red]" if (a, b) in red else ""};\n'
                           for a, b in sorted(edges))
            out.write("}\n")
    return 0 if ok else 1


def self_test():
    """Build toy crates in a temp dir and check what is found."""
    def run(name, files, **flags):
        for rel, text in files.items():
            (Path(tmp) / name / "src" / rel).parent.mkdir(parents=True, exist_ok=True)
            (Path(tmp) / name / "src" / rel).write_text(text)
        with contextlib.redirect_stdout(io.StringIO()) as out:
            code = report(Path(tmp) / name, **flags)
        return code, out.getvalue(), analyze(Path(tmp) / name, flags.get("no_tests"))[1]

    with tempfile.TemporaryDirectory() as tmp:
        ab = {"lib.rs": "pub mod a;\npub mod b;\n", "main.rs": "use crate::b;\n"}  # main: skipped
        code, out, _ = run("pair", {**ab, "a/mod.rs": "pub mod x;\npub mod y;\n",
                                    "a/x.rs": "use super::y::Y;", "b/mod.rs": "use crate::a::x::X;",
                                    "a/y.rs": "struct Y(crate::a::x::X);"})
        assert code == 0 and "largest circle 2 files" in out and "tolerated" in out, out
        assert "src/main.rs" not in out, out
        code, out, _ = run("three", {"lib.rs": "mod x;\nmod y;\nmod z;\n", "y.rs": "use super::z;",
                                     "x.rs": "use crate::y::Y;", "z.rs": "fn f() {crate::x::g()}"})
        assert code == 1 and "largest circle 3 files" in out, out
        assert "src/z.rs:1  crate::x::g" in out, out
        code, out, _ = run("cross", {**ab, "a/mod.rs": "pub mod p;\npub use p::P;\n",
                                     "a/p.rs": "use crate::b::q::Q;\n", "b/mod.rs": "pub mod q;\n",
                                     "b/q.rs": "use crate::a::P;\n"}, allow_folder_cycles=True)
        assert code == 1 and "1 file circle across folders" in out and "1 folder cycle" in out, out
        assert "src/a/mod.rs:2  use p::P" in out and "src/b/mod.rs ->" not in out, out

        syntax = {"lib.rs": "pub mod a;\npub mod m;\n", "a/b.rs": "", "a/d.rs": "",
                  "a/mod.rs": "pub mod b;\npub mod d;\npub mod z;\n#[cfg(test)]\nmod t;\n",
                  "a/t.rs": "use crate::m::u;\n", "m/mod.rs": "pub mod u;\n",
                  "a/z.rs": "// use crate::m::u::X;\n/// crate::m::u\n//! crate::m::u\n"
                            "/* crate::m::u /* nested */ crate::m::u */\n"
                            "const S: &str = \"crate::m::u\"; const R: &str = r#\"crate::m::u\"#;\n"
                            "const C: char = '\"'; fn f<'a>(x: &'a str) {}\n"
                            "macro_rules! m { () => { $crate::m::u::X } }\n"
                            "#[cfg(test)]\nmod tests {\n use super::*;\n use crate::m::u::T;\n}\n",
                  "m/u.rs": "use crate::a::{b::C, d::{E, F}};\nfn g() { super::super::a::z::f(); }"}
        lib_edges = {("src/m/u.rs", "src/a/b.rs"), ("src/m/u.rs", "src/a/d.rs"),
                     ("src/m/u.rs", "src/a/z.rs")}
        *_, edges = run("syntax", syntax)
        assert set(edges) == lib_edges | {("src/a/z.rs", "src/m/u.rs"),
                                          ("src/a/t.rs", "src/m/u.rs")}, edges
        assert [t for _, t, _ in edges["src/m/u.rs", "src/a/d.rs"]] == [
            "use crate::a::d::E", "use crate::a::d::F"], edges
        merged = [*describe("f", edges["src/m/u.rs", "src/a/d.rs"])]
        assert merged == ["f:1  use crate::a::d::{E, F}"], merged
        assert edges["src/a/z.rs", "src/m/u.rs"] == [(11, "use crate::m::u::T", True)], edges
        *_, edges = run("syntax", syntax, no_tests=True)
        assert set(edges) == lib_edges, edges
        with contextlib.redirect_stderr(io.StringIO()):
            assert main([str(Path(tmp) / "none")]) == 2
    print("self-test: OK")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("root", nargs="?", type=Path, default=Path(__file__).resolve().parent.parent,
                    help="crate root (default: the parent of .ci/)")
    ap.add_argument("--no-tests", action="store_true", help="drop edges of #[cfg(test)] code")
    ap.add_argument("--allow-folder-cycles", action="store_true", help="pass folder cycles")
    ap.add_argument("--dot", metavar="FILE", help="write the file graph as Graphviz")
    ap.add_argument("--self-test", action="store_true", help="run the built-in tests")
    args = ap.parse_args(argv)
    if args.self_test:
        return self_test()
    if not (args.root / "src").is_dir():
        print(f"import_cycles: no src/ directory in {args.root}", file=sys.stderr)
        return 2
    return report(args.root, args.no_tests, args.allow_folder_cycles, args.dot)


if __name__ == "__main__":
    sys.exit(main())
