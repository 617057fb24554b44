#!/usr/bin/env python3
"""Builds the single header nuc.hpp from the parts in src/.

Each part is a slice of the library in pipeline order (the file name's number
sets the order). A part may hold a line `//@@IMPLEMENTATION`: what stands above
it goes to the declaration half of nuc.hpp, what stands below goes to the
implementation half (compiled only where NUC_IMPLEMENTATION is defined).

    python3 tools/amalgamate.py            # rewrite nuc.hpp
    python3 tools/amalgamate.py --check    # exit 1 if nuc.hpp is stale (CI)
    python3 tools/amalgamate.py --with wip/x.hpp -o /tmp/nuc.hpp   # try a part
"""
import argparse, pathlib, re, sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
MARK = "//@@IMPLEMENTATION"

def build(extra):
    extra = [pathlib.Path(p).resolve() for p in extra]
    # a --with part replaces the src/ part of the same name (work in progress on it)
    names = {p.name for p in extra}
    parts = [p for p in sorted((ROOT / "src").glob("[0-9][0-9]_*.hpp")) if p.name not in names]
    parts += extra
    parts.sort(key=lambda p: p.name)
    decl, impl, toc = [], [], []
    for p in parts:
        text = p.read_text()
        # a part under development may include nuc.hpp itself; drop that line
        text = re.sub(r'^#include "(\.\./)?nuc\.hpp"\s*\n', "", text, flags=re.M)
        head, sep, tail = text.partition(MARK + "\n")
        for m in re.finditer(r"^// \[SECTION\] (.*)$", head, flags=re.M):
            toc.append(m.group(1))
        decl.append(f"// ---- {p.name} " + "-" * max(0, 70 - len(p.name)) + "\n" + head)
        if sep:
            impl.append(f"// ---- {p.name} (implementation) " + "-" * max(0, 53 - len(p.name)) + "\n" + tail)
    pre = (ROOT / "src" / "prelude.txt").read_text()
    pre = pre.replace("@TOC@", "\n".join("//   " + t for t in toc))
    out = [pre, "#ifndef NUC_HPP_INCLUDED\n#define NUC_HPP_INCLUDED\n\n"]
    out += decl
    out.append("\n#endif // NUC_HPP_INCLUDED\n\n")
    out.append("#if defined(NUC_IMPLEMENTATION) && !defined(NUC_IMPLEMENTATION_DONE)\n"
               "#define NUC_IMPLEMENTATION_DONE\n\n")
    out += impl
    out.append("\n#endif // NUC_IMPLEMENTATION\n")
    return "".join(out)

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", default=str(ROOT / "nuc.hpp"))
    ap.add_argument("--with", dest="extra", action="append", default=[])
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args()
    text = build(a.extra)
    out = pathlib.Path(a.o)
    if a.check:
        if not out.exists() or out.read_text() != text:
            print("nuc.hpp is stale: run python3 tools/amalgamate.py", file=sys.stderr)
            return 1
        return 0
    if not out.exists() or out.read_text() != text:
        out.write_text(text)
    return 0

if __name__ == "__main__":
    sys.exit(main())
