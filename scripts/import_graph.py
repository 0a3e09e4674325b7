"""Import graph of the synth package: modules per folder, import cycles, private names.

Reads every ``synth/**/*.py`` as text (nothing is imported) and counts every import,
those inside functions included.  An edge A -> B means module A imports module B (``from
.x import y`` counts as an import of ``x``, and also of ``x.y`` when that is a module).

Usage::

    python scripts/import_graph.py            # summary: folders, cycles, private names
    python scripts/import_graph.py --edges    # every edge, one per line
    python scripts/import_graph.py --mermaid  # the package-level graph for docs/develop.md

Exits 1 when there is a cycle or a private name used outside its module.
"""
from __future__ import annotations

import ast
import collections
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "synth"


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PKG.rglob("*.py")) if ".venv" not in p.parts}


def _resolve(mod: str, is_pkg: bool, level: int, target: str | None) -> str:
    if level == 0:
        return target or ""
    base = mod.split(".")
    if not is_pkg:
        base = base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def scan(mods: dict[str, Path]):
    """Edges (importer -> imported, both synth modules) and private names used across modules."""
    edges: dict[str, set[str]] = collections.defaultdict(set)
    private: list[tuple[str, str, str]] = []      # (user, owner module, name)
    for mod, path in mods.items():
        tree = ast.parse(path.read_text(), str(path))
        is_pkg = path.name == "__init__.py"
        aliases: dict[str, str] = {}              # local name -> synth module
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.name in mods and a.name.startswith("synth"):
                        edges[mod].add(a.name)
                        aliases[(a.asname or a.name).split(".")[0]] = a.name if a.asname else "synth"
            elif isinstance(node, ast.ImportFrom):
                src = _resolve(mod, is_pkg, node.level, node.module)
                if not src.startswith("synth"):
                    continue
                for a in node.names:
                    sub = f"{src}.{a.name}"
                    if sub in mods:                # from .pkg import module
                        edges[mod].add(sub)
                        aliases[a.asname or a.name] = sub
                    else:
                        if src in mods:
                            edges[mod].add(src)
                        if a.name.startswith("_") and not a.name.startswith("__"):
                            private.append((mod, src, a.name))
        for node in ast.walk(tree):                # module._name attribute use
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                owner = aliases[node.value.id]
                if owner != mod:
                    private.append((mod, owner, node.attr))
    for m in mods:
        edges.setdefault(m, set())
        edges[m].discard(m)
    return edges, private


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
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
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def package_of(mod: str, mods: dict[str, Path]) -> str:
    """The subpackage of a module; a top-level module (synth.errors) stands for itself."""
    if mods[mod].name == "__init__.py" or mod.count(".") == 1:
        return mod
    return mod.rsplit(".", 1)[0]


def main(argv: list[str]) -> int:
    mods = modules()
    edges, private = scan(mods)
    if "--edges" in argv:
        for a in sorted(edges):
            for b in sorted(edges[a]):
                print(f"{a} -> {b}")
        return 0
    if "--mermaid" in argv:
        pk = collections.defaultdict(set)
        for a, bs in edges.items():
            for b in bs:
                pa, pb = package_of(a, mods), package_of(b, mods)
                if pa != pb and pa.count(".") == pb.count(".") == 1 and pb != "synth.errors" \
                        and pa != "synth.__main__":
                    pk[pa].add(pb)
        print("graph TD")
        for a in sorted(pk):
            for b in sorted(pk[a]):
                print(f"  {a.replace('synth.', '')} --> {b.replace('synth.', '')}")
        return 0
    folders = collections.Counter(str(p.parent.relative_to(ROOT)) for p in mods.values())
    print("modules per folder:")
    for f, n in sorted(folders.items()):
        print(f"  {f + '/':22s} {n}")
    print(f"  {'total':22s} {sum(folders.values())}")
    cyc = cycles(edges)
    print(f"import cycles (strongly connected components, imports inside functions counted): {len(cyc)}")
    for c in cyc:
        print("  " + " <-> ".join(m.replace("synth.", "") for m in c))
    pk = {}
    for a, bs in edges.items():
        pa = package_of(a, mods)
        pk.setdefault(pa, set()).update(package_of(b, mods) for b in bs)
        pk[pa].discard(pa)
    pcyc = cycles(pk)
    print(f"import cycles between subpackages: {len(pcyc)}")
    for c in pcyc:
        print("  " + " <-> ".join(c))
    print(f"private names used outside their module: {len(set(private))}")
    for user, owner, name in sorted(set(private)):
        print(f"  {user} uses {owner}.{name}")
    return 1 if cyc or pcyc or private else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
