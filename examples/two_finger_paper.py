"""Reproduce the paper: Tests 1-3 on its two-finger hand, our figures beside the paper's.

Runs the paper's Test 1 (joint tracking of 0.2 sin(πt) and a 20° step),
Test 2 (fingertip 1 onto the grasped object, with and without the impedance
loop) and Test 3 (Test 2 with noise on the measured contact force); prints a
table of our figures beside the paper's and writes PNG figures like the
paper's Figures 6-13, the runs (.npz) and ``results.json``. The same as
``multifinger paper``. Every choice where the paper is silent is in
docs/control.md.

Run:
    python examples/two_finger_paper.py [--out DIR] [--duration-scale X]
"""

from __future__ import annotations

import sys

from multifinger.cli import main

if __name__ == "__main__":
    sys.exit(main(["paper", *sys.argv[1:]]))
