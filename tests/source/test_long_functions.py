#!/usr/bin/env python3
"""scripts/long_functions.py finds what it should (a self-test on synthetic sources), then
holds the tree to it: no function over 100 lines in common/, server/ or client/."""
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "long_functions.py"


def run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True)


def body(lines):
    return "".join(f"  x += {i};\n" for i in range(lines))


def main():
    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / "a.cpp"
        # 98 body lines + the two brace lines: exactly 100, allowed. One more: refused. A
        # member function in a class, braces in strings and comments, and a lambda inside.
        src.write_text("namespace n {\nint F() {\n" + body(98) + "}\n}\n")
        assert run(d).returncode == 0, "a 100-line function is allowed"
        src.write_text("namespace n {\nint F() {\n" + body(99) + "}\n}\n")
        r = run(d)
        assert r.returncode == 1 and "F is 101 lines" in r.stdout, r.stdout
        src.write_text("struct S {\n  void G() const {\n  const char* s = \"{{{\"; // {\n"
                       + "  auto f = [] { return 1; };\n" + body(98) + "  }\n};\n")
        r = run(d)
        assert r.returncode == 1 and "G is 102 lines" in r.stdout, r.stdout
        src.write_text("const int kTable[] = {\n" + "1,\n" * 200 + "};\n")
        assert run(d).returncode == 0, "an initializer is data, not a function"
    r = run(str(ROOT / "common"), str(ROOT / "server"), str(ROOT / "client"))
    if r.returncode != 0:
        print("functions over 100 lines (split them into named steps):\n" + r.stdout)
        return 1
    print("self-test passed; no function over 100 lines")
    return 0


if __name__ == "__main__":
    sys.exit(main())
