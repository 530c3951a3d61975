#!/usr/bin/env python3
"""Module layering check: within each crate, the files import each other only downward.

For every crate under crates/ (or the crate folders given), reads each file's references to
its sibling modules (`use crate::name`, `crate::name::...`, `use crate::{a, b}`), leaving out
comments (doc links are not imports) and the `#[cfg(test)]` module at the end of a file, and
fails when the references make a circle. Prints each crate's modules from the bottom floor up
(a module's floor is one more than the highest floor it imports), so ARCHITECTURE.md's
layering can be checked against what the code does.

Usage: python3 tools/check-modules.py [CRATE_DIR ...]   (default: every crate in crates/)
"""

import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def strip(text: str) -> str:
    """Source without line comments, block comments and the trailing test module."""
    m = re.search(r"^#\[cfg\(test\)\]\s*\n\s*mod tests\b", text, re.M)
    if m:
        text = text[: m.start()]
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return "\n".join(line.split("//", 1)[0] for line in text.splitlines())


def references(text: str, modules: set) -> set:
    refs = set(re.findall(r"\bcrate::([a-z_][a-z0-9_]*)", text))
    for group in re.findall(r"\bcrate::\{([^}]*)\}", text):
        refs.update(re.findall(r"(?:^|,)\s*([a-z_][a-z0-9_]*)", group))
    return refs & modules


def modules_of(src: pathlib.Path) -> dict:
    """Module name -> file, for the crate's top-level modules (a `name/mod.rs` or
    `name.rs` with its folder counts as one)."""
    out = {}
    for f in sorted(src.glob("*.rs")):
        if f.stem not in ("lib", "main"):
            out[f.stem] = [f] + sorted((src / f.stem).rglob("*.rs"))
    for d in sorted(p for p in src.iterdir() if p.is_dir()):
        if (d / "mod.rs").exists():
            out[d.name] = sorted(d.rglob("*.rs"))
    return out


def circles(graph: dict) -> list:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                found.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def floors(graph: dict) -> dict:
    memo = {}

    def floor(v):
        if v not in memo:
            memo[v] = 0
            memo[v] = 1 + max((floor(w) for w in graph[v] if w != v), default=0)
        return memo[v]

    for v in graph:
        floor(v)
    return memo


def check(crate: pathlib.Path) -> bool:
    src = crate / "src"
    if not src.is_dir():
        return True
    mods = modules_of(src)
    names = set(mods)
    graph = {
        m: references("\n".join(strip(f.read_text()) for f in files), names) - {m}
        for m, files in mods.items()
    }
    bad = circles(graph)
    name = crate.name
    if bad:
        for comp in bad:
            print(f"FAIL: {name}: modules import each other in a circle: {', '.join(comp)}")
            for m in comp:
                ins = sorted(graph[m] & set(comp))
                print(f"  {m} -> {', '.join(ins)}")
        return False
    fl = floors(graph)
    by = {}
    for m, f in fl.items():
        by.setdefault(f, []).append(m)
    layers = " < ".join("{" + ", ".join(sorted(by[f])) + "}" for f in sorted(by))
    print(f"{name}: no module circle; floors from the bottom: {layers}")
    return True


def main(argv):
    crates = [pathlib.Path(a) for a in argv] or sorted(
        p for p in (ROOT / "crates").iterdir() if (p / "Cargo.toml").exists()
    )
    ok = all([check(c) for c in crates])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
