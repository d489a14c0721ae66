"""Compiled URScript kept on disk, for the next emulator process.

Theory of operation
-------------------
Drivers upload the same large control script every time they connect (ur_rtde's 50 kB,
UR's client library's 1,250 lines), and a test suite starts a robot process for every test:
compiling such a program costs 0.2-0.4 s of each start, several seconds on a loaded machine,
where ur_rtde gives its script 5 s to start. A compiled program is immutable and depends only
on its text, the software version it was compiled for and the compiler, so it is pickled
into a file named by the hash of the three and read back by the next process (~0.05 s).

* Kept: programs of at least :data:`MIN_CHARS` characters (a short one compiles faster than
  it loads) that compiled. At most :data:`MAX_FILES` files: writing one more removes the
  least recently used.
* Where: ``$RTDE_EMU_CACHE``, else ``$XDG_CACHE_HOME/rtde-emu``, else ``~/.cache/rtde-emu``;
  ``RTDE_EMU_CACHE=off`` keeps nothing. A folder that cannot be made or written keeps
  nothing, silently: the program is compiled as without the cache.
* The compiler's identity is a hash of the script package's sources (grammar, parser,
  resolver, builtins, availability table) and of the version table, so a changed compiler
  never reads a file an older one wrote.
* A file that does not load (cut short, written by another Python) is compiled again and
  replaced. Files are written whole under a temporary name, then renamed.
* Writing is off the compile's path: the program is returned at once and pickled (~40 ms
  for a 50 kB script) by a daemon thread. UR's client library gives the program it sends
  500 ms to start and connect back, which a new text's compile alone nearly fills. At exit,
  writes still queued get up to :data:`EXIT_FLUSH_S`; :func:`flush` waits for them.
* Trust: the files are pickles, read only from the user's own cache folder (as Python's
  bytecode cache is); the folder is made private (0700).
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import hashlib
import logging
import os
import pickle
import queue
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import MappingProxyType
from typing import Any

from rtde_emu.script import Program
from rtde_emu.versions import Version

log = logging.getLogger(__name__)

MIN_CHARS = 8_000
"""Shorter programs are not kept: they compile in less time than a file takes to load."""

MAX_FILES = 64
"""Compiled programs kept at most (a few MB)."""

EXIT_FLUSH_S = 1.0
"""How long an exiting process waits for the programs it still has to write."""

STALE_TMP_S = 3600.0
"""A temporary file this old was left by a process that died while writing: removed."""

_PACKAGE = Path(__file__).resolve().parents[1]


def cache_dir() -> Path | None:
    """The folder of compiled programs, or None when ``RTDE_EMU_CACHE=off``."""
    chosen = os.environ.get("RTDE_EMU_CACHE", "")
    if chosen.lower() in ("off", "0", "no", "false"):
        return None
    if chosen:
        return Path(chosen)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rtde-emu"


@functools.cache
def compiler_id() -> str:
    """A hash of everything a compiled program depends on besides its text and version."""
    h = hashlib.sha256(f"{sys.version_info[:2]} {pickle.HIGHEST_PROTOCOL}".encode())
    script = _PACKAGE / "script"
    sources = [*sorted(script.rglob("*.py")), *sorted(script.glob("*.lark"))]
    for f in [*sources, _PACKAGE / "versions.py"]:
        h.update(f.relative_to(_PACKAGE).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cached_compile(
    text: str, version: Version | None, compile_fn: Callable[[str, Version | None], Program]
) -> Program:
    """``compile_fn(text, version)``, read from the cache when an earlier process kept it."""
    folder = cache_dir() if len(text) >= MIN_CHARS else None
    if folder is None:
        return compile_fn(text, version)
    key = hashlib.sha256(f"{compiler_id()} {version}\n{text}".encode()).hexdigest()[:32]
    path = folder / f"{key}.program"
    program = _load(path)
    if program is not None:
        return program
    program = compile_fn(text, version)  # a compile error propagates: nothing is kept
    _writes.put((folder, path, program))
    _start_writer()
    return program


_writes: queue.Queue[tuple[Path, Path, Program]] = queue.Queue()
_writer_lock = threading.Lock()
_writer: threading.Thread | None = None


def _start_writer() -> None:
    global _writer
    with _writer_lock:
        if _writer is None:
            _writer = threading.Thread(target=_write_loop, name="program-cache", daemon=True)
            _writer.start()
            atexit.register(flush, EXIT_FLUSH_S)


def _write_loop() -> None:
    while True:
        folder, path, program = _writes.get()
        try:
            _store(folder, path, program)
        finally:
            _writes.task_done()


def flush(timeout: float = 10.0) -> bool:
    """Wait until every program handed to the writer is on disk (or was not kept); False
    if that took longer than ``timeout`` seconds."""
    done = threading.Event()

    def join() -> None:
        _writes.join()
        done.set()

    threading.Thread(target=join, daemon=True).start()
    return done.wait(timeout)


def _load(path: Path) -> Program | None:
    try:
        data = path.read_bytes()
    except OSError:
        return None
    try:
        program = pickle.loads(data)  # noqa: S301 - the user's own cache folder (see above)
    except Exception:  # noqa: BLE001 - a bad file is compiled again and replaced
        log.debug("compiled-program cache: %s does not load; compiling again", path)
        return None
    if not isinstance(program, Program):
        return None
    with contextlib.suppress(OSError):
        os.utime(path)  # recently used: pruned last
    return program


class _Pickler(pickle.Pickler):
    """Pickles the read-only mappings a compiled program holds as plain dicts."""

    def reducer_override(self, obj: Any) -> Any:
        if type(obj) is MappingProxyType:
            return _read_only, (dict(obj),)
        return NotImplemented


def _read_only(d: dict[Any, Any]) -> MappingProxyType[Any, Any]:
    return MappingProxyType(d)


def _store(folder: Path, path: Path, program: Program) -> None:
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as f:
            _Pickler(f, protocol=pickle.HIGHEST_PROTOCOL).dump(program)
        os.replace(tmp, path)
    except (OSError, RecursionError, pickle.PicklingError) as exc:
        log.debug("compiled-program cache: not kept (%s)", exc)
        _unlink(Path(tmp))
        return
    _prune(folder)


def _unlink(path: Path) -> None:
    with contextlib.suppress(OSError):
        path.unlink()


def _prune(folder: Path) -> None:
    try:
        files = [(p.stat().st_mtime, p) for p in folder.glob("*.program")]
        stale = [p for p in folder.glob("*.tmp") if time.time() - p.stat().st_mtime > STALE_TMP_S]
    except OSError:
        return
    for _, p in sorted(files)[: max(0, len(files) - MAX_FILES)]:
        _unlink(p)
    for p in stale:
        _unlink(p)
