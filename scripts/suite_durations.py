"""Where the test suite's time goes: per-file totals and the slowest tests of a JUnit XML.

Usage::

    python -m pytest --junitxml=/tmp/suite.xml
    python scripts/suite_durations.py /tmp/suite.xml [--top 30]

Each test's time is its setup + call + teardown (pytest's JUnit default), so a
module fixture counts on the first test that uses it. With ``--dist loadfile``
a file is one worker's, whole: the per-file totals are what the order of
``LONGEST_FIRST`` in tests/conftest.py is kept from (longest first).
"""

from __future__ import annotations

import argparse
import collections
import sys
import xml.etree.ElementTree as ET


def main(argv: list[str] | None = None) -> int:
    """Print the per-file totals and the slowest tests; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("xml", help="a pytest --junitxml report")
    parser.add_argument("--top", type=int, default=30, help="how many files and tests to list")
    args = parser.parse_args(argv)
    per_file: collections.Counter[str] = collections.Counter()
    count: collections.Counter[str] = collections.Counter()
    tests: list[tuple[float, str]] = []
    for case in ET.parse(args.xml).getroot().iter("testcase"):
        module = case.get("classname", "").split("::")[0]
        # tests.test_x.TestClass -> tests/test_x.py
        parts = module.split(".")
        while len(parts) > 2 and parts[-1][:1].isupper():
            parts.pop()
        path = "/".join(parts) + ".py"
        t = float(case.get("time", 0.0))
        per_file[path] += t
        count[path] += 1
        tests.append((t, f"{path}::{case.get('name')}"))
    total = sum(per_file.values())
    print(f"{total:.1f} s over {sum(count.values())} tests (the sum over the workers)\n")
    print("   s   tests  file")
    for path, t in per_file.most_common(args.top):
        print(f"{t:6.1f} {count[path]:6d}  {path}")
    print("\n   s  test")
    for t, name in sorted(tests, reverse=True)[: args.top]:
        print(f"{t:6.2f}  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
