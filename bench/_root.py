"""The repository root on ``sys.path``, for the bench scripts.

A bench script runs from the repository root as ``.venv/bin/python bench/x.py``, which puts
``bench/`` first on the path, not the root: the test kit the scripts share with the tests
(``tests.support``: launcher, RTDE, dashboard and primary clients) would not import, and
``rtde_emu`` would come from wherever the virtual environment installed it rather than from
this checkout. Each script imports this module before the project's own (``import _root``,
or ``from _root import ROOT`` where it uses the path), which puts the root first, once.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
