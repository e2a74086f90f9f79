"""A checkout's figures for a newcomer: the docs' sizes, the longest functions, the roots' numpydoc sections.

    python tools/code_metrics.py CHECKOUT [CHECKOUT ...]

For each checkout (run in a child with it first on ``sys.path``): the bytes of ``docs/design.md``,
``docs/results.md``, all of ``docs/*.md`` and ``docs/decisions/``; the dates and commit hashes in the first two and
the section-number citations (a section sign and a digit) in the code; the five longest functions of ``wmr_gym``,
``tuners`` and ``baselines`` (by source lines, decorators and docstring included, as ``tests/test_layout.py``
counts); and of the callables in ``wmr_gym.__all__`` and ``tuners.__all__``, how many have a Parameters section.
"""

from __future__ import annotations

import json
import subprocess
import sys

CHILD = r"""
import ast, inspect, json, pathlib, sys
root = pathlib.Path(sys.argv[1]); sys.path.insert(0, str(root))
docs = {p.name: p.stat().st_size for p in (root / "docs").glob("*.md")}
decisions = sorted((root / "docs" / "decisions").glob("[0-9]*.md"))
import re
log = "".join((root / "docs" / n).read_text() for n in ("design.md", "results.md"))
dates = len(re.findall(r"\b20\d\d-\d\d-\d\d\b", log))
hashes = len([h for h in re.findall(r"\b[0-9a-f]{7,10}\b", log) if re.search(r"[a-f]", h) and re.search(r"\d", h)])
cites = sum(len(re.findall("\u00a7 ?[0-9]", p.read_text(errors="replace")))
            for pkg in ("wmr_gym", "tuners", "baselines") for p in (root / pkg).rglob("*.py"))
longest = []
for pkg in ("wmr_gym", "tuners", "baselines"):
    for path in (root / pkg).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                start = min([node.lineno] + [d.lineno for d in node.decorator_list])
                longest.append((node.end_lineno - start + 1, f"{path.relative_to(root)}:{node.name}"))
import wmr_gym, tuners
cover = {}
for mod in (wmr_gym, tuners):
    names = [n for n in mod.__all__ if callable(getattr(mod, n, None)) and not n.isupper()]
    have = [n for n in names if "Parameters\n" in (inspect.getdoc(getattr(mod, n)) or "")]
    cover[mod.__name__] = [len(have), len(names)]
print(json.dumps({"design": docs.get("design.md", 0), "results": docs.get("results.md", 0),
                  "docs": sum(docs.values()), "decisions": [len(decisions), sum(p.stat().st_size for p in decisions)],
                  "dates": dates, "hashes": hashes, "cites": cites,
                  "longest": sorted(longest, reverse=True)[:5], "numpydoc": cover}))
"""


def main(argv=None) -> int:
    for path in argv if argv is not None else sys.argv[1:]:
        out = subprocess.run([sys.executable, "-c", CHILD, path], capture_output=True, text=True, check=True)
        m = json.loads(out.stdout.strip().splitlines()[-1])
        print(
            f"{path}: design.md {m['design'] / 1e3:.0f} KB, results.md {m['results'] / 1e3:.0f} KB, "
            f"docs/*.md {m['docs'] / 1e3:.0f} KB, docs/decisions/ {m['decisions'][0]} files "
            f"{m['decisions'][1] / 1e3:.0f} KB; dates {m['dates']} and hashes {m['hashes']} in design.md and "
            f"results.md; section-number cites in the code {m['cites']}; Parameters sections: "
            + ", ".join(f"{k} {a} of {b}" for k, (a, b) in m["numpydoc"].items())
        )
        for n, where in m["longest"]:
            print(f"    {n:4d} lines  {where}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
