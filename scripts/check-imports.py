#!/usr/bin/env python3
"""No module imports one that imports it back (issue 35): finds the pairs of modules that import each
other among the files of crates/*/src (a parent module and its own child excepted: the parent
declares its children and is their facade) and among python/firefront's modules, and exits 1
if there is one.

Rust: a file is a module. `use crate::a::b`, `super::x`, `self::x` and paths `crate::a::f(…)` in
code are imports of the file that defines the item; a name that a module re-exports (`pub use`)
is followed to the file that defines it, so a facade (the crate root, a `mod.rs`, a config
module re-exporting the sections that live beside their code) is not an importer of what it
re-exports, and `mod x;` declares rather than imports.
Python: `from .x import`, `from firefront.x import`, `import firefront.x`, and `from . import
y` / `from firefront import y` (the package root, unless y is a module).
Usage: scripts/check-imports.py [ROOT]"""
import os
import re
import sys

root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), ".."))


def rust_modules(src):
    """module path (tuple) -> file"""
    mods = {}
    for d, _, files in os.walk(src):
        for f in files:
            if not f.endswith(".rs"):
                continue
            p = os.path.join(d, f)
            rel = os.path.relpath(p, src)[:-3].split(os.sep)
            if rel[-1] in ("mod", "lib", "main"):
                rel = rel[:-1]
            mods[tuple(rel)] = p
    return mods


def strip_comments(text):
    text = re.sub(r"//[^\n]*", "", text)
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    text = re.sub(r'"(?:[^"\\]|\\.)*"', '""', text)
    return text


def resolve(mods, path):
    """longest module prefix of `path` that is a file"""
    for k in range(len(path), -1, -1):
        if tuple(path[:k]) in mods:
            return tuple(path[:k])
    return None


def use_paths(text):
    """every `crate::…`, `super::…`, `self::…` path, with `use` groups expanded one level"""
    out = []
    for m in re.finditer(r"\buse\s+([^;]+);", text):
        out.extend(expand(m.group(1).replace(" ", "").replace("\n", "")))
    for m in re.finditer(r"(?<![\w:])((?:crate|super|self)(?:::\w+)+)", text):
        out.append(m.group(1).split("::"))
    return out


def expand(tree):
    # a::b::{c, d::e} -> [a,b,c], [a,b,d,e]
    if "{" not in tree:
        return [tree.split("::")]
    i = tree.index("{")
    head = [p for p in tree[:i].split("::") if p]
    inner = tree[i + 1 : tree.rindex("}")]
    parts, depth, cur = [], 0, ""
    for ch in inner:
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        depth += ch == "{"
        depth -= ch == "}"
        cur += ch
    parts.append(cur)
    res = []
    for p in parts:
        if p:
            for q in expand(p):
                res.append(head + q)
    return res or [head]


def absolute(m, path):
    if path[0] == "crate":
        return list(path[1:])
    if path[0] == "super":
        base = list(m)
        while path and path[0] == "super":
            base = base[:-1]
            path = path[1:]
        return base + list(path)
    if path[0] == "self":
        return list(m) + list(path[1:])
    return None


def reexports(mods):
    """(module, name) -> absolute path of what `pub use` re-exports under that name"""
    out = {}
    for m, f in mods.items():
        text = strip_comments(open(f, encoding="utf-8").read())
        for u in re.finditer(r"\bpub(?:\([^)]*\))?\s+use\s+([^;]+);", text):
            for path in expand(u.group(1).replace(" ", "").replace("\n", "")):
                name = path[-1]
                if "as" in name:
                    continue
                full = absolute(m, path)
                if full is None:  # `pub use child::X` relative to this module
                    full = list(m) + path
                out[(m, name)] = full
    return out


def defining(mods, rex, full, depth=0):
    """the file that defines what `full` names, through re-exports"""
    t = resolve(mods, full)
    if t is None or depth > 8:
        return t
    rest = full[len(t):]
    if rest and (t, rest[0]) in rex:
        return defining(mods, rex, rex[(t, rest[0])] + rest[1:], depth + 1)
    return t


def rust_graph(src):
    mods = rust_modules(src)
    rex = reexports(mods)
    g = {m: set() for m in mods}
    for m, f in mods.items():
        text = strip_comments(open(f, encoding="utf-8").read())
        text = re.sub(r"\bpub(?:\([^)]*\))?\s+use\s+[^;]+;", "", text)  # re-exports: followed, not imports
        for path in use_paths(text):
            full = absolute(m, path)
            if full is None:
                continue
            t = defining(mods, rex, full)
            if t is not None and t != m:
                g[m].add(t)
        # a parent reaching into its child by the child's name (`child::x`, `use child::x`)
        for child in [c for c in mods if len(c) == len(m) + 1 and c[: len(m)] == m]:
            for u in re.finditer(r"(?<![\w:])" + child[-1] + r"((?:::\w+)+)", text):
                t = defining(mods, rex, list(child) + u.group(1).split("::")[1:])
                if t is not None and t != m:
                    g[m].add(t)
    return g


def py_graph(pkg):
    mods = {}
    for f in os.listdir(pkg):
        if f.endswith(".py"):
            mods[f[:-3]] = os.path.join(pkg, f)
    g = {m: set() for m in mods}
    # compiled modules (the Rust extension `_firefront`, its stub `.pyi`) are modules too
    known = set(mods) | {"_firefront"} | {f.split(".")[0] for f in os.listdir(pkg) if f.endswith((".pyi", ".so", ".pyd"))}
    for m, f in mods.items():
        text = open(f, encoding="utf-8").read()
        for a in re.findall(r"^\s*from\s+(?:\.|firefront\.)(\w+)\s+import", text, re.M):
            if a in mods and a != m:
                g[m].add(a)
        for paren, plain in re.findall(r"^\s*from\s+(?:\.|firefront)\s+import\s+(?:\(([^)]*)\)|([\w ,]+))", text, re.M):
            names = paren or plain
            for a in re.findall(r"\w+", re.sub(r"#[^\n]*", "", names)):
                if a in mods and a != m:
                    g[m].add(a)
                elif a not in known and m != "__init__":
                    g[m].add("__init__")
        for a in re.findall(r"^\s*import\s+firefront\.(\w+)", text, re.M):
            if a in mods and a != m:
                g[m].add(a)
    return g


def ancestor(a, b):
    return len(a) < len(b) and tuple(b[: len(a)]) == tuple(a)


def circles(g, tree=True):
    """pairs of modules that import each other (a parent and its child excepted in Rust, where the
    parent is the facade that declares and dispatches to its children)"""
    found = []
    for a in sorted(g):
        for b in sorted(g[a]):
            if a < b and a in g.get(b, ()) and not (tree and (ancestor(a, b) or ancestor(b, a))):
                found.append([a, b])
    return found


bad = 0
crates = os.path.join(root, "crates")
for c in sorted(os.listdir(crates)):
    src = os.path.join(crates, c, "src")
    if not os.path.isdir(src):
        continue
    for cyc in circles(rust_graph(src)):
        bad += 1
        names = ["::".join(m) or "lib" for m in cyc]
        print(f"crates/{c}: " + " -> ".join(names + [names[0]]))
pkg = os.path.join(root, "python", "firefront")
if os.path.isdir(pkg):
    for cyc in circles(py_graph(pkg), tree=False):
        bad += 1
        print("python/firefront: " + " -> ".join(cyc + [cyc[0]]))
print(f"check-imports: {bad} circle(s)", file=sys.stderr)
sys.exit(1 if bad else 0)
