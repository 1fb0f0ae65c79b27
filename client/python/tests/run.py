#!/usr/bin/env python3
"""Runs the client's unittest modules, with NumPy or with it hidden.

    run.py [--numpy | --no-numpy] [MODULE ...]     (default: every test_*.py here)

--numpy fails at once when NumPy cannot be imported (so a run meant to cover the NumPy path
cannot quietly cover the list path twice); --no-numpy makes `import numpy` fail in this
process, as on an interpreter without it. Exit status 0 when every test passed.
"""

import argparse
import importlib
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--numpy", action="store_true", help="require NumPy")
    mode.add_argument("--no-numpy", action="store_true", help="hide NumPy")
    parser.add_argument("modules", nargs="*", help="test modules (default: all)")
    args = parser.parse_args()

    if args.no_numpy:
        sys.modules["numpy"] = None  # `import numpy` now raises ImportError
        os.environ["SINDYRL_TEST_NUMPY"] = "absent"
    elif args.numpy:
        try:
            importlib.import_module("numpy")
        except ImportError:
            sys.exit("run.py --numpy: {} cannot import numpy (Debian: python3-numpy)".format(
                sys.executable))
        os.environ["SINDYRL_TEST_NUMPY"] = "present"

    sys.path.insert(0, HERE)
    sys.path.insert(0, os.path.dirname(HERE))
    loader = unittest.TestLoader()
    if args.modules:
        suite = loader.loadTestsFromNames(args.modules)
    else:
        suite = loader.discover(HERE, pattern="test_*.py", top_level_dir=HERE)
    result = unittest.TextTestRunner(verbosity=2).run(suite)
    if result.testsRun == 0:
        sys.exit("run.py: no test ran")
    sys.exit(0 if result.wasSuccessful() else 1)


if __name__ == "__main__":
    main()
