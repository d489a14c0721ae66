"""The test kit: what the tests, the benchmarks (``bench/``) and the fuzz harness use to start
robots and talk to them, in one place instead of a copy in each file.

* :mod:`tests.support.launcher`: start ``python -m rtde_emu --host H ...`` and wait until its
  dashboard greets; claim loopback addresses (the pytest plugin's own launcher,
  :mod:`rtde_emu.testing`, which cannot import from ``tests/``).
* :mod:`tests.support.rtde`: a small hand-written RTDE client (protocol 1 or 2 handshake,
  output recipe, start, data packages) and the packet framing under it.
* :mod:`tests.support.dashboard`: a dashboard (29999) connection, a line out and a line back.
* :mod:`tests.support.primary`: a primary-interface (30001) listener that collects the robot
  messages.
* :mod:`tests.support.polling`: ``until(check, timeout)``.
* :mod:`tests.support.controller`: the in-process controller tests' ways of loading and running
  a program.

The real third-party clients (ur_rtde, urx, ISCoin, UR's RTDE client, the URBasic copy in
``tests/e2e/urbasic_client.py``) stay in the tests that check them: this kit is the project's
own client code. Nothing here knows how the emulator works inside.

Importing this package imports none of its modules (a benchmark's watcher process takes only
the RTDE client); import what you use: ``from tests.support.rtde import subscribe``. Bench
scripts get the repository root on ``sys.path`` from ``bench/_root.py``.
"""
