#!/usr/bin/env python3
"""Lists C++ functions longer than a limit (default 100 lines), body braces included.

A heuristic brace matcher, not a parser: a `{` opened directly in a namespace or class scope
whose preceding declaration contains a `)` is a function body (lambdas and blocks inside it
count toward it). Strings, characters and comments are blanked first. The ctest
"source/no function over 100 lines" (tests/source/test_long_functions.py) runs it over common/,
server/ and client/; the ISA-templated rollout kernel is exempt, and generated sources live in
the build tree, which it does not read.
"""
import re
import sys
from pathlib import Path

EXEMPT = ("rollout_kernel_impl.inc",)


def blank(text):
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i)); i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j])); i = j
        elif text.startswith('R"', i):
            m = re.match(r'R"([^(]*)\(', text[i:])
            end = text.find(")" + m.group(1) + '"', i) + len(m.group(1)) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:end])); i = end
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + " " * (j - i - 1) + c); i = j + 1
        else:
            out.append(c); i += 1
    return "".join(out)


def functions(path):
    text = blank(path.read_text())
    stack, start, found = [], 0, []
    line = 1
    for i, c in enumerate(text):
        if c == "\n":
            line += 1
        elif c == "{":
            head = text[start:i]
            scope = stack[-1][0] if stack else "ns"
            if scope in ("ns", "class"):
                if re.search(r"\bnamespace\b|extern\s*$", head):
                    kind = "ns"
                elif re.search(r"\b(class|struct|union|enum)\b", head) and "(" not in head:
                    kind = "class"
                elif ")" in head and not re.search(r"=\s*$", head.strip()):
                    kind = "fn"
                else:
                    kind = "other"
            else:
                kind = "other"
            name = ""
            if kind == "fn":
                m = re.findall(r"([~\w:]+(?:operator\s*\S+)?)\s*\(", head)
                name = m[0] if m else "?"
            stack.append((kind, line, name))
            start = i + 1
        elif c == "}":
            if stack:
                kind, first, name = stack.pop()
                if kind == "fn":
                    found.append((line - first + 1, first, name))
            start = i + 1
        elif c == ";":
            start = i + 1
    return found


def main():
    limit = 100
    args = sys.argv[1:]
    if args and args[0].startswith("--limit="):
        limit = int(args.pop(0).split("=")[1])
    bad = []
    for root in args:
        for p in sorted(Path(root).rglob("*")):
            if p.suffix not in (".cpp", ".hpp", ".inc") or p.name in EXEMPT:
                continue
            for length, first, name in functions(p):
                if length > limit:
                    bad.append(f"{p}:{first}: {name} is {length} lines (limit {limit})")
    print("\n".join(bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
