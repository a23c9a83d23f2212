"""The C++ baseline: the Pinocchio calls of one closed-loop step, in a compiled loop.

Builds a small C++ program against the headers and libraries that the ``pin``
wheel installs (its cmeel prefix) plus Eigen's headers (``cmeel-eigen``). When
a compiler or a header is missing, :func:`cpp_step_us` returns None and the
benchmark reports "n/a" instead of a number.
"""

from __future__ import annotations

import shutil
import subprocess
import sysconfig
from pathlib import Path

PROGRAM = r"""
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>
#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/jacobian.hpp"

int main(int argc, char** argv) {
  // The model file (written by cpp_loop.py) lists every joint (revolute about
  // z) and fingertip frame: parent, placement (R row-major, p), inertia.
  std::ifstream file(argv[1]);
  int steps = std::atoi(argv[2]);
  pinocchio::Model model;
  std::string kind;
  std::vector<pinocchio::FrameIndex> tips;
  auto read_se3 = [&file]() {
    Eigen::Matrix3d R; Eigen::Vector3d p;
    for (int i = 0; i < 9; ++i) file >> R(i / 3, i % 3);
    file >> p[0] >> p[1] >> p[2];
    return pinocchio::SE3(R, p);
  };
  while (file >> kind) {
    if (kind == "gravity") {
      file >> model.gravity.linear()[0] >> model.gravity.linear()[1] >> model.gravity.linear()[2];
    } else if (kind == "joint") {
      std::string name; int parent; file >> name >> parent;
      pinocchio::SE3 placement = read_se3();
      double m, c[3], I[6];
      file >> m >> c[0] >> c[1] >> c[2];
      for (double& x : I) file >> x;
      auto jid = model.addJoint(parent, pinocchio::JointModelRZ(), placement, name);
      model.appendBodyToJoint(jid, pinocchio::Inertia(m, Eigen::Vector3d(c[0], c[1], c[2]),
          pinocchio::Symmetric3(I[0], I[1], I[2], I[3], I[4], I[5])));
    } else if (kind == "tip") {
      std::string name; int parent; file >> name >> parent;
      pinocchio::SE3 placement = read_se3();
      tips.push_back(model.addFrame(pinocchio::Frame(name, parent, placement,
                                                     pinocchio::OP_FRAME)));
    }
  }
  pinocchio::Data data(model);
  const int n = model.nv, nf = (int)tips.size();
  Eigen::VectorXd q = Eigen::VectorXd::Constant(n, 0.3), v = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd goal = Eigen::VectorXd::Constant(n, 0.4), tau(n), a(n), w(3 * nf), f(3 * nf);
  Eigen::MatrixXd J6(6, n), J(3 * nf, n);
  Eigen::VectorXd x(3 * nf), xd(3 * nf), anchors = Eigen::VectorXd::Zero(3 * nf);
  const double dt = 1e-3, kp = 100, kv = 20, k = 1.0, cf = -1.8089;
  double check = 0;
  auto t0 = std::chrono::steady_clock::now();
  for (int s = 0; s < steps; ++s) {
    pinocchio::computeJointJacobians(model, data, q);
    pinocchio::updateFramePlacements(model, data);
    for (int i = 0; i < nf; ++i) {
      J6.setZero();
      pinocchio::getFrameJacobian(model, data, tips[i], pinocchio::LOCAL_WORLD_ALIGNED, J6);
      J.middleRows(3 * i, 3) = J6.topRows(3);
      x.segment(3 * i, 3) = data.oMf[tips[i]].translation();
    }
    xd.noalias() = J * v;
    f = k * (x - anchors);
    a = kp * (goal - q) - kv * v;
    pinocchio::rnea(model, data, q, v, a);
    w = -1.0 * x - 1.0 * xd + cf * f;
    tau = data.tau + J.transpose() * w;
    pinocchio::aba(model, data, q, v, tau - J.transpose() * f);
    v += dt * data.ddq;
    q += dt * v;
    check += q[0];
  }
  double us = std::chrono::duration<double, std::micro>(
      std::chrono::steady_clock::now() - t0).count() / steps;
  std::printf("%.6f %g\n", us, check);
  return 0;
}
"""


def _prefix() -> Path:
    return Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"


def build(workdir: Path) -> Path | None:
    """Compile the loop once; returns the executable, or None if it cannot be built."""
    exe = workdir / "pinocchio_step_loop"
    if exe.exists():
        return exe
    cxx = shutil.which("g++") or shutil.which("c++")
    prefix = _prefix()
    if cxx is None or not (prefix / "include" / "eigen3" / "Eigen" / "Core").exists():
        return None
    src = workdir / "pinocchio_step_loop.cpp"
    src.write_text(PROGRAM)
    cmd = [
        cxx,
        # -O2, not -O3, and no -march=native: against this wheel's
        # libpinocchio_default, -O3 -DNDEBUG aborts with boost::bad_get and
        # -march=native changes Eigen's alignment (an ABI mismatch).
        "-O2",
        "-DNDEBUG",
        "-std=c++17",
        str(src),
        "-o",
        str(exe),
        f"-I{prefix / 'include'}",
        f"-I{prefix / 'include' / 'eigen3'}",
        f"-L{prefix / 'lib'}",
        f"-Wl,-rpath,{prefix / 'lib'}",
        "-lpinocchio_default",
        # The definitions Pinocchio's CMake targets export (its joint variant has
        # more alternatives than Boost's defaults; the algorithms are instantiated
        # in libpinocchio_default).
        "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
        "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
        "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
        "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
        "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        (workdir / "pinocchio_step_loop.log").write_text(done.stderr)
        return None
    return exe


def write_model(hand, path: Path) -> bool:
    """Write ``hand``'s Pinocchio model in the program's plain format.

    Returns False for models the program cannot rebuild (joints other than
    revolute about z).
    """
    m = hand.model
    lines = ["gravity " + " ".join(repr(float(x)) for x in m.gravity.linear)]

    def se3(placement) -> str:
        return " ".join(
            repr(float(x)) for x in [*placement.rotation.ravel(), *placement.translation]
        )

    for j in range(1, m.njoints):
        if m.joints[j].shortname() != "JointModelRZ":
            return False
        inertia = m.inertias[j]
        i = inertia.inertia
        sym = [i[0, 0], i[0, 1], i[1, 1], i[0, 2], i[1, 2], i[2, 2]]
        lines.append(
            f"joint {m.names[j]} {m.parents[j]} {se3(m.jointPlacements[j])} "
            f"{inertia.mass!r} " + " ".join(repr(float(x)) for x in [*inertia.lever, *sym])
        )
    for fid in hand.tip_frame_ids:
        frame = m.frames[fid]
        lines.append(f"tip {frame.name} {frame.parentJoint} {se3(frame.placement)}")
    path.write_text("\n".join(lines) + "\n")
    return True


def cpp_step_us(hand, steps: int, workdir: Path) -> float | None:
    """µs per step of the compiled loop for ``hand`` (best of 3), or None."""
    exe = build(workdir)
    model_file = workdir / f"{hand.model.name}_cpp.txt"
    if exe is None or not write_model(hand, model_file):
        return None
    best = None
    for _ in range(3):
        done = subprocess.run(
            [str(exe), str(model_file), str(steps * 10)], capture_output=True, text=True
        )
        if done.returncode != 0:
            return None
        us = float(done.stdout.split()[0])
        best = us if best is None else min(best, us)
    return best
