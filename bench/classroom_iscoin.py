"""The classroom: N students, N robots, one machine, each running unmodified ISCoin at once.

    python bench/classroom_iscoin.py --iscoin PATH [--robots 3] [--first 127.0.0.21]

PATH is a checkout of ISCoin (``6figuress/ur3e-control``; it is not part of this project: its
own dependencies, opencv-python(-headless), requests, scipy, six, must be importable by the
Python running this script; the emulators run on the checkout's ``.venv``). The script starts one emulator per student on consecutive
loopback addresses, then runs the same scenario against all of them at the same time, one
process per student: construct ISCoin, reset_error, two movej (0.8 rad on the leading joint:
UR's trapezoid gives 1.512 s), a 5 cm movel, gripper activate/close/open, one camera image.
It prints per robot the wall-clock durations and whether every check passed.

URBasic writes its event and data logs into ``ur_log/`` under the current directory; each
student's process runs in its own folder under a fresh temporary directory (printed at the
end), so a run leaves nothing in the checkout.
"""

import json
import logging
import multiprocessing as mp
import os
import sys
import tempfile
import time

HOME = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
AWAY = [0.8, -1.2708, 1.2708, -1.5708, -1.5708, 0.5]  # leading joint 0.8 rad


def expected_movej(d: float, a: float = 1.4, v: float = 1.05) -> float:
    return d / v + v / a if d > v * v / a else 2 * (d / a) ** 0.5


def scenario(host: str, out: "mp.Queue", log_dir: str) -> None:
    os.makedirs(log_dir, exist_ok=True)
    os.chdir(log_dir)  # URBasic's ur_log/ lands here, not in the caller's directory
    from urbasic import TCP6D, ISCoin, Joint6D

    res: dict = {"host": host, "checks": {}}
    try:
        t0 = time.monotonic()
        iscoin = ISCoin(host, logging_level=logging.WARNING)
        res["construct_s"] = round(time.monotonic() - t0, 2)
        rc = iscoin.robot_control
        res["checks"]["reset_error"] = bool(rc.reset_error())
        for name, target in (("movej_away", AWAY), ("movej_home", HOME)):
            t = time.monotonic()
            rc.movej(Joint6D.createFromRadList(target))
            dt = time.monotonic() - t
            q = rc.get_actual_joint_positions().toList()
            err = max(abs(a - b) for a, b in zip(q, target, strict=False))
            res[name + "_s"] = round(dt, 3)
            res["checks"][name] = err < 1e-3
        pose = rc.get_actual_tcp_pose()
        goal = TCP6D.createFromMetersRadians(
            pose.x + 0.05, pose.y, pose.z - 0.03, pose.rx, pose.ry, pose.rz
        )
        t = time.monotonic()
        rc.movel(goal)
        res["movel_s"] = round(time.monotonic() - t, 3)
        p2 = rc.get_actual_tcp_pose()
        res["checks"]["movel"] = bool(
            max(abs(a - b) for a, b in zip(p2.toList()[:3], goal.toList()[:3], strict=False)) < 1e-3
        )
        g = iscoin.gripper
        t = time.monotonic()
        g.activate()
        g.waitUntilActive()
        res["gripper_activate_s"] = round(time.monotonic() - t, 2)
        res["checks"]["gripper_active"] = bool(g.isActivated())
        g.close()
        g.waitUntilStopped()
        g.open()
        g.waitUntilStopped()
        res["checks"]["gripper_open"] = g.getPosition() < 10
        img = iscoin.camera.getImageAsOpenCvNpArray()
        res["checks"]["camera"] = bool(img is not None and img.shape[0] == 480 and img.std() > 1)
        iscoin.close()
    except Exception as exc:  # report, do not hide
        res["error"] = repr(exc)
    res["ok"] = "error" not in res and all(res["checks"].values())
    out.put(res)


def main() -> None:
    import argparse
    import subprocess
    from pathlib import Path

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iscoin", required=True, type=Path, help="an ISCoin checkout")
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--first", default="127.0.0.21")
    ap.add_argument(
        "--emulator-python",
        default=None,
        help="Python with rtde_emu installed (default: the checkout's .venv)",
    )
    args = ap.parse_args()
    sys.path.insert(0, str(args.iscoin.resolve()))  # ISCoin: a checkout of its own
    from _root import ROOT

    from tests.support.launcher import launch, stop_process

    base, n = args.first.rsplit(".", 1)
    hosts = [f"{base}.{int(n) + i}" for i in range(args.robots)]
    emus: list[subprocess.Popen[bytes]] = []
    try:
        python = args.emulator_python or str(ROOT / ".venv" / "bin" / "python")
        for h in hosts:
            emus.append(launch(h, python=python, cwd=ROOT, timeout=30.0))
        run(hosts)
    finally:
        for e in emus:
            stop_process(e)


def run(hosts: list[str]) -> None:
    q: mp.Queue = mp.Queue()
    logs = tempfile.mkdtemp(prefix="classroom-iscoin-")
    procs = [mp.Process(target=scenario, args=(h, q, os.path.join(logs, h))) for h in hosts]
    for p in procs:
        p.start()
    results = [q.get(timeout=300) for _ in procs]
    for p in procs:
        p.join(10)
    print(f"movej expected (UR trapezoid): {expected_movej(0.8):.3f} s")
    for r in sorted(results, key=lambda r: r["host"]):
        print(json.dumps(r))
    print(f"URBasic logs (ur_log/ per robot): {logs}")


if __name__ == "__main__":
    main()
